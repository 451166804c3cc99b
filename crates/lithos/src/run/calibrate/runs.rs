//! The calibration's virtual tests: each a case file written under `OUT/runs/NAME/` and run
//! as `lithos run` would, in parallel; a resumed calibration takes those that finished.

use super::*;

impl Calibration<'_> {
    /// The case file of one virtual test.
    pub(super) fn case_text(&self, p: &Point, specimen: &str, density: f64, vtu: bool) -> String {
        let m = &p.micro;
        let b = &self.base;
        let (kt, rt) = (m.ks_kn * m.kn, m.rs_rn * m.rn);
        let mut t = String::new();
        let title = self.cf.case.title.clone().unwrap_or_default();
        t.push_str(&format!(
            "# written by lithos's calibration ({title}); run it with `lithos run`\n\
             title = {:?}\njob = \"{}\"\ndimension = {}\nseed = {}\n",
            format!("{} ({})", p.name, p.test.job()),
            p.test.job(),
            self.d,
            p.seed
        ));
        if b.sphere_inertia_2d {
            t.push_str("sphere_inertia_2d = true\n");
        }
        // (a sweep run keeps its tables and pictures, not the VTU series, and a tenth of the
        // history rows)
        t.push_str(&format!(
            "\n[output]\nsnapshots = {}\nhistory_rows = {}\nvtu = {vtu}\n",
            if vtu { 10 } else { 0 },
            if vtu { 1000 } else { 100 }
        ));
        t.push_str(&format!(
            "\n[contact]\nkn = {:?}\nkt = {:?}\nfriction = {:?}\n",
            m.kn, kt, b.friction
        ));
        match &b.cemented {
            None => t.push_str(&format!(
                "\n[bonds]\ngap = {:?}\nkn = {:?}\nkt = {:?}\nstrength_normal = {:?}\nstrength_tangential = {:?}\n",
                m.gap, m.kn, kt, m.rn, rt
            )),
            // the levers in the cement's terms (`Cemented`), a flat joint's held keys after
            Some(c) => {
                t.push_str(&format!(
                    "\n[bonds]\nmodel = \"{}\"\ngap = {:?}\ncement_modulus = {:?}\ncement_shear_ratio = {:?}\n\
                     radius_multiplier = {:?}\ntensile_strength = {:?}\ncohesion = {:?}\n",
                    c.model.name(),
                    m.gap,
                    self.cement_modulus(m),
                    m.ks_kn,
                    m.lambda,
                    m.rn,
                    rt
                ));
                for &(k, v) in &c.held {
                    let v = c.value(k, v, m);
                    // (the element count is an integer key)
                    if k == "elements" {
                        t.push_str(&format!("{k} = {}\n", v as u16));
                    } else {
                        t.push_str(&format!("{k} = {v:?}\n"));
                    }
                }
            }
        }
        if let Some(v) = b.shear_friction {
            t.push_str(&format!("shear_friction = {v:?}\n"));
        }
        if let Some(v) = b.weibull_modulus {
            t.push_str(&format!("weibull_modulus = {v:?}\n"));
        }
        if matches!(p.loading, Loading::Elastic { .. }) {
            t.push_str("unbreakable = true\n");
        }
        t.push_str(&format!(
            "\n[damping]\nalpha_t = {:?}\nalpha_r = {:?}\n",
            b.alpha_t, b.alpha_r
        ));
        t.push_str(&format!(
            "\n[[particles]]\nkind = \"file\"\npath = {specimen:?}\ndensity = {density:?}\n"
        ));
        t.push_str("\n[test]\n");
        for l in &b.test_lines {
            t.push_str(l);
            t.push('\n');
        }
        if let Loading::Elastic {
            max_strain,
            velocity,
        } = p.loading
        {
            t.push_str(&format!(
                "max_strain = {max_strain:?}\nplaten_velocity = {velocity:?}\n"
            ));
        }
        t
    }

    /// The runs of a sweep: `knob` of `micro` at each of `xs`, on each of `seeds`, each of
    /// `tests`, in that order (the measurements come back in it); `name(i, test, seed)` names
    /// each run's folder.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn sweep_points(
        &self,
        knob: Knob,
        xs: &[f64],
        seeds: &[u64],
        tests: &[Test],
        micro: Micro,
        loading: Loading,
        name: impl Fn(usize, Test, u64) -> String,
    ) -> Vec<Point> {
        let mut pts = vec![];
        for (i, &x) in xs.iter().enumerate() {
            for &seed in seeds {
                for &test in tests {
                    let mut m = micro;
                    knob.set(&mut m, x);
                    pts.push(Point {
                        name: name(i, test, seed),
                        test,
                        micro: m,
                        seed,
                        loading,
                    });
                }
            }
        }
        pts
    }

    /// The full tests (UCS, and Brazilian where the case has a disc) of `micro` on `seeds`,
    /// seed by seed.
    pub(super) fn full_tests(&self, stage: &str, seeds: &[u64], micro: Micro) -> Vec<Point> {
        let x = [Knob::Rn.get(&micro)];
        self.sweep_points(
            Knob::Rn,
            &x,
            seeds,
            &self.tests(),
            micro,
            Loading::Full,
            |_, t, s| format!("{stage}_{}_seed{s}", t.job()),
        )
    }

    /// Runs the points in parallel; their measurements in the list's order.
    pub(super) fn run_points(&self, points: &[Point]) -> Result<Vec<Measured>, Halt> {
        let results: Vec<Result<Measured, RunError>> = points
            .par_iter()
            .map(|p| {
                let (path, density) = self
                    .specimen(p.test, p.seed)
                    .ok_or_else(|| RunError::Output(format!("no specimen for {}", p.name)))?;
                let dir = self.out.join("runs").join(&p.name);
                let text = self.case_text(p, &path.to_string_lossy(), density, false);
                let case_path = dir.join("case.toml");
                // resumed: a run of the same case that finished is taken as it is (its bits
                // are what it would give again)
                let s = match self.finished(&case_path, &text) {
                    Some(s) => s,
                    None => {
                        std::fs::create_dir_all(&dir)?;
                        crate::io::atomic_write(&case_path, text.as_bytes())?;
                        let cf = CaseFile::parse(&text, &case_path.to_string_lossy(), &dir)?;
                        let opts = RunOptions {
                            out_dir: dir,
                            progress: None,
                            stop: self.opts.stop.clone(),
                            resume: false,
                            ranks: None,
                        };
                        run_case(&cf, &opts)?
                    }
                };
                let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
                let m = Measured {
                    e: f("youngs_modulus_pa"),
                    nu2: f("poisson_ratio"),
                    ucs: f("peak_stress_pa"),
                    sigma_t: f("tensile_strength_pa"),
                };
                self.done.fetch_add(1, Ordering::Relaxed);
                self.tick();
                Ok(m)
            })
            .collect();
        if let Some(status) = self.stopped() {
            return Err(Halt::Stopped(status));
        }
        let mut out = Vec::with_capacity(points.len());
        let mut runs = self.runs.lock().unwrap_or_else(|e| e.into_inner());
        for (p, r) in points.iter().zip(results) {
            let m = r?;
            runs.push((p.name.clone(), p.micro, p.seed, m));
            out.push(m);
        }
        Ok(out)
    }

    /// With `--resume`, the summary of a run of exactly this case that ended by itself.
    pub(super) fn finished(&self, case_path: &std::path::Path, text: &str) -> Option<Value> {
        if !self.opts.resume || std::fs::read_to_string(case_path).ok()? != text {
            return None;
        }
        let dir = case_path.parent()?;
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).ok()?).ok()?;
        matches!(
            s["status"].as_str(),
            Some("completed" | "no_peak" | "stopped")
        )
        .then_some(s)
    }
}
