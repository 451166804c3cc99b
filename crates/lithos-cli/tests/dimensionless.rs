//! The dimensionless relationships of the bonded-particle model, eqs. (57)-(59), on one
//! packing (the 387-disc UCS specimen, 2D): `E = k_n Phi_E(k_t/k_n, ...)`,
//! `nu = Phi_nu(k_t/k_n, ...)`, `sigma_c = (R_n / r) Phi_c(...)`. What calibration inverts
//! (docs/theory.md "Dimensionless relationships"), checked on the virtual UCS test as a user runs it.

mod common;
use common::*;

struct Ucs {
    e: f64,
    nu: f64,
    peak: f64,
}

fn ucs(name: &str, text: &str) -> Ucs {
    let s = lab_run(name, text);
    let get = |k: &str| {
        s[k].as_f64()
            .unwrap_or_else(|| panic!("{name}: no {k} in {s}"))
    };
    Ucs {
        e: get("youngs_modulus_pa"),
        nu: get("poisson_ratio"),
        peak: get("peak_stress_pa"),
    }
}

/// The paper's sandstone parameters on the example specimen, with the springs and the
/// strengths each multiplied.
fn case(stiffness: f64, strength: f64, specimen: &str) -> String {
    let base = lab_case("ucs_2d.toml", "");
    let (kn, kt, rn) = (
        1.61129e10 * stiffness,
        0.3222e10 * stiffness,
        2.9e4 * strength,
    );
    base.replace("kn = 1.61129e10", &format!("kn = {kn:e}"))
        .replace("kt = 0.3222e10", &format!("kt = {kt:e}"))
        .replace(
            "strength_normal = 2.9e4",
            &format!("strength_normal = {rn:e}"),
        )
        .replace(
            "strength_tangential = 2.9e4",
            &format!("strength_tangential = {rn:e}"),
        )
        .replace(
            &format!(
                "{}/specimens/ucs_10x20_2d.xyzr",
                std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("../../examples")
                    .display()
            ),
            specimen,
        )
}

/// The specimen `name` (of examples/specimens) with every length multiplied by `s`, written
/// beside the tests' runs.
fn scaled_specimen_of(name: &str, s: f64) -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(root.join("specimens").join(name)).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with('#') || line.trim().is_empty() {
            out.push_str(line);
        } else {
            let v: Vec<String> = line
                .split_whitespace()
                .map(|x| format!("{:.15e}", x.parse::<f64>().unwrap() * s))
                .collect();
            out.push_str(&v.join(" "));
        }
        out.push('\n');
    }
    let p = tmp(&format!("dimensionless-specimen-{name}")).join("scaled.xyzr");
    std::fs::write(&p, out).unwrap();
    p.display().to_string()
}

fn scaled_specimen(s: f64) -> String {
    scaled_specimen_of("ucs_10x20_2d.xyzr", s)
}

/// Eq. (57): the elastic constants scale with the springs (both doubled: E doubles, nu
/// stays); eq. (59): the strength scales with the bond strengths at fixed stiffness (UCS
/// doubles with R_n, R_t), and with R_n / r: a specimen three times larger in every length
/// with R_n x 3 gives the same E, nu and UCS, and with R_n unchanged a third of the UCS.
/// The tolerances: 0.5 % and 0.002 for E and nu, 8 % for the strength ratio, 0.5 %
/// for the scaled specimen, 5 % for its UCS / 3.
#[test]
fn the_macroscopic_properties_follow_the_dimensionless_relationships() {
    let here = {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
        format!("{}/specimens/ucs_10x20_2d.xyzr", root.display())
    };
    let base = ucs("dimensionless-base", &case(1.0, 1.0, &here));
    let stiff = ucs("dimensionless-stiff", &case(2.0, 1.0, &here));
    let strong = ucs("dimensionless-strong", &case(1.0, 2.0, &here));
    let big = scaled_specimen(3.0);
    let large = ucs("dimensionless-large", &case(1.0, 3.0, &big));
    let large_weak = ucs("dimensionless-large-weak", &case(1.0, 1.0, &big));
    let rel = |a: f64, b: f64| a / b - 1.0;
    println!(
        "E {:.4e} Pa, nu {:.4}, UCS {:.4e} Pa; 2 kn: E x {:.5}, nu {:+.4}; 2 Rn: UCS x {:.4}; \
         x3 with 3 Rn: E {:+.2e}, nu {:+.4}, UCS {:+.2e}; x3: UCS x {:.4}",
        base.e,
        base.nu,
        base.peak,
        stiff.e / base.e,
        stiff.nu - base.nu,
        strong.peak / base.peak,
        rel(large.e, base.e),
        large.nu - base.nu,
        rel(large.peak, base.peak),
        large_weak.peak / base.peak
    );
    assert!((stiff.e / base.e / 2.0 - 1.0).abs() < 5e-3);
    assert!((stiff.nu - base.nu).abs() < 2e-3);
    assert!((strong.peak / base.peak / 2.0 - 1.0).abs() < 0.08);
    assert!(rel(large.e, base.e).abs() < 5e-3);
    assert!((large.nu - base.nu).abs() < 2e-3);
    assert!(rel(large.peak, base.peak).abs() < 5e-3);
    assert!((large_weak.peak / base.peak * 3.0 - 1.0).abs() < 0.05);
}

/// Eq. (59) for the tensile strength: the Brazilian disc (620 discs) three times larger in
/// every length with R_n, R_t x 3 gives the same sigma_t (dynamically similar: within 0.5 %,
/// the bound; to round-off measured).
#[test]
fn the_tensile_strength_follows_the_length_scaling() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let here = format!("{}/specimens/disc_20_2d.xyzr", root.display());
    let text = |strength: f64, specimen: &str| {
        let rn = format!("{:e}", 2.9e4 * strength);
        lab_case("brazilian_2d.toml", "")
            .replace(
                "strength_normal = 2.9e4",
                &format!("strength_normal = {rn}"),
            )
            .replace(
                "strength_tangential = 2.9e4",
                &format!("strength_tangential = {rn}"),
            )
            .replace(&here, specimen)
    };
    let sigma = |name: &str, t: &str| lab_run(name, t)["tensile_strength_pa"].as_f64().unwrap();
    let base = sigma("dimensionless-disc", &text(1.0, &here));
    let big = scaled_specimen_of("disc_20_2d.xyzr", 3.0);
    let large = sigma("dimensionless-disc-large", &text(3.0, &big));
    println!(
        "sigma_t {base:.6e} Pa; x3 with 3 Rn: {:+.2e}",
        large / base - 1.0
    );
    assert!((large / base - 1.0).abs() < 5e-3);
}
