//! `lithos`: the command-line program.
//!
//! Built with the `mpi` feature, it starts MPI: under `mpirun -np N` (N > 1) a case's run
//! (`lithos run`, the lab tests) and the benchmark workloads are split among the N processes
//! (`lithos::distributed`), rank 0 printing and writing the files.

#[cfg(feature = "mpi")]
mod mpi_comm;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use lithos::run::{run_case_file, Progress, RunOptions, StopRequest};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "lithos",
    version,
    about = "Coupled discrete/finite element simulation of rock"
)]
struct Cli {
    /// Worker threads (default: all cores). Results are the same bits for any number.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

/// What every way of running a case takes.
#[derive(Args)]
struct RunArgs {
    /// The case file (TOML).
    case: PathBuf,
    /// Output folder (default: out/<case name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// No progress display.
    #[arg(long)]
    quiet: bool,
    /// Continue from the newest checkpoint in the output folder, appending to its outputs.
    #[arg(long)]
    resume: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case file (any job: the file says which).
    Run(RunArgs),
    /// Generate a specimen: `lithos run` of a case with job = "specimen".
    Specimen(RunArgs),
    /// A virtual laboratory test: `lithos run` of a case with job = "ucs", "brazilian",
    /// "biaxial" or "triaxial" (the test named must be the case's job).
    Test {
        /// ucs, brazilian, biaxial (2D) or triaxial (3D).
        test: String,
        #[command(flatten)]
        args: RunArgs,
    },
    /// Calibrate the particle parameters to a rock's E, nu, UCS and sigma_t: `lithos run` of
    /// a case with job = "calibrate" (exit code 4: a target out of reach).
    Calibrate(RunArgs),
    /// Draw the cutting force of several cuts on one PNG (the paper's Fig. 25): each RUN is an
    /// output folder with its history.csv, given as DIR or LABEL=DIR.
    CompareCuts {
        /// Output folders of the runs, DIR or LABEL=DIR (at least one).
        #[arg(required = true)]
        runs: Vec<String>,
        /// The tool's name (`[[tools]] name`).
        #[arg(long, default_value = "pick")]
        tool: String,
        /// The picture to write.
        #[arg(long, default_value = "cutting_forces.png")]
        out: PathBuf,
        /// The force's unit for the axis: N/m in 2D, N in 3D.
        #[arg(long, default_value = "N/m")]
        unit: String,
    },
    /// Measure microseconds per particle-step on the shared benchmark workloads.
    Bench {
        /// The shared benchmark folder (its gen/*.xyzr, gen/*.bonds); default: the states
        /// shipped with lithos (B1_s, B2, B3).
        #[arg(long)]
        data: Option<PathBuf>,
        /// Workloads: B1_s, B1_l, B1_t4, B1_t5, B1_w2, B2, B2_w2, B3, B2_parallel, B3_parallel (particles, the last two with parallel bonds; B1_l, B1_t4, B1_t5, B1_w2 and B2_w2 need --data: bench/compare.py and bench/weak_scaling.py write them), F1_H8, F1_T4, F1_Q4, F1_T3 (finite
        /// elements; F1_H8_1pt, F1_Q4_1pt one-point with hourglass springs), comma separated.
        #[arg(long, default_value = "B1_s,B2,B3")]
        workloads: String,
        /// Steps per workload (default: the peers' counts).
        #[arg(long)]
        steps: Option<u64>,
        /// Repetitions; the fastest is reported.
        #[arg(long, default_value_t = 1)]
        repeat: usize,
    },
}

/// The processes this one runs with: MPI's world when built with the `mpi` feature and
/// started by `mpirun` with more than one process; none otherwise.
type Ranks = Option<Arc<dyn lithos::distributed::comm::Comm>>;

fn main() {
    let cli = Cli::parse();
    #[cfg(feature = "mpi")]
    let (universe, ranks): (_, Ranks) = match mpi_comm::start() {
        Some((u, c)) => {
            let several = lithos::distributed::comm::Comm::size(&c) > 1;
            let ranks: Ranks = if several { Some(Arc::new(c)) } else { None };
            (Some(u), ranks)
        }
        None => {
            eprintln!("error: MPI did not start with serialized threading");
            std::process::exit(1);
        }
    };
    #[cfg(not(feature = "mpi"))]
    let ranks: Ranks = None;
    let code = run_cli(cli, ranks);
    // MPI is finalized before the exit, which skips destructors
    #[cfg(feature = "mpi")]
    drop(universe);
    std::process::exit(code);
}

fn run_cli(cli: Cli, ranks: Ranks) -> i32 {
    if cli.threads == Some(0) {
        eprintln!("error: --threads must be at least 1");
        return 2;
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = cli.threads {
        builder = builder.num_threads(n);
    }
    let pool = match builder.build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start the worker threads: {e}");
            return 1;
        }
    };
    // Under mpirun every process runs the command alike; the first speaks and writes files.
    let speaks = ranks.as_ref().is_none_or(|c| c.rank() == 0);
    lithos::io::set_writes_files(speaks);
    if !speaks && matches!(cli.command, Command::CompareCuts { .. }) {
        return 0;
    }
    // The whole run executes on a pool thread, so that the step's parallel loops run inline
    // there instead of waking another thread several times a step.
    pool.install(|| match cli.command {
        Command::Run(args) => run(args, ranks),
        Command::Specimen(args) => run_job(args, "specimen", ranks),
        Command::Calibrate(args) => run_job(args, "calibrate", ranks),
        Command::Test { test, args } => {
            if ["ucs", "brazilian", "biaxial", "triaxial"].contains(&test.as_str()) {
                run_job(args, &test, ranks)
            } else {
                if speaks {
                    eprintln!(
                        "error: test \"{test}\" is not known; allowed are ucs, brazilian, biaxial, triaxial"
                    );
                }
                2
            }
        }
        Command::CompareCuts {
            runs,
            tool,
            out,
            unit,
        } => compare_cuts(&runs, &tool, &out, &unit),
        Command::Bench {
            data,
            workloads,
            steps,
            repeat,
        } => bench(data.as_deref(), &workloads, steps, repeat, ranks.as_ref()),
    })
}

/// Runs a case after checking that its job is `job`.
fn run_job(args: RunArgs, job: &str, ranks: Ranks) -> i32 {
    let speaks = ranks.as_ref().is_none_or(|c| c.rank() == 0);
    match lithos::io::case::CaseFile::read(&args.case) {
        Ok(cf) if cf.case.job.name() == job => run(args, ranks),
        _ if !speaks => 2,
        Ok(cf) => {
            eprintln!(
                "error: {}: `job` is \"{}\", not \"{job}\"; run it with `lithos run`",
                args.case.display(),
                cf.case.job
            );
            2
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}

/// The closing line of a run: its job's key figures.
fn headline(s: &serde_json::Value) -> String {
    let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
    match s["job"].as_str().unwrap_or("") {
        "specimen" => format!(
            "{} particles, porosity {:.4} (interior {:.4}), mean overlap {:.2e} d, Z_mech {:.2}",
            s["particles"],
            f("porosity"),
            f("porosity_interior"),
            f("mean_overlap_relative"),
            f("z_mechanical")
        ),
        "ucs" | "biaxial" | "triaxial" => format!(
            "peak stress {:.4e} Pa at strain {:.3e}, E {:.4e} Pa, nu {:.3}",
            f("peak_stress_pa"),
            f("strain_at_peak"),
            f("youngs_modulus_pa"),
            f("poisson_ratio")
        ),
        "brazilian" => format!("tensile strength {:.4e} Pa", f("tensile_strength_pa")),
        "calibrate" => {
            let a = |k: &str| s["achieved"][k].as_f64().unwrap_or(f64::NAN);
            let found = format!(
                "kn {:.4e}, ks {:.4e}, Rn {:.4e}, Rs {:.4e}, gap {:.4}",
                f("kn_pa"),
                f("ks_pa"),
                f("rn_n_per_m"),
                f("rs_n_per_m"),
                f("bond_gap")
            );
            if s["achieved"].as_object().is_none_or(|m| m.is_empty()) {
                return format!("{found} (no verification seeds)");
            }
            format!(
                "{found}; achieved E {:.4e} Pa, nu {:.3}, UCS {:.4e} Pa, sigma_t {:.4e} Pa",
                a("youngs_modulus_pa"),
                a("poisson_ratio"),
                a("peak_stress_pa"),
                a("tensile_strength_pa")
            )
        }
        _ => format!(
            "{} particles, {} steps (dt = {:.3e} s), {} of {} bonds broken, energy balance error {:.2e}",
            s["particles"],
            s["steps"],
            f("time_step_s"),
            s["bonds_broken"],
            s["bonds_initial"],
            f("energy_balance_error")
        ),
    }
}

/// `lithos run` (and the commands over it), split among `ranks` if there are several; the
/// first rank alone shows progress and messages.
fn run(args: RunArgs, ranks: Ranks) -> i32 {
    let RunArgs {
        case,
        out,
        quiet,
        resume,
    } = args;
    let speaks = ranks.as_ref().is_none_or(|c| c.rank() == 0);
    let quiet = quiet || !speaks;
    let case = case.as_path();
    let out_dir = out.unwrap_or_else(|| {
        let stem = case
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "case".into());
        PathBuf::from("out").join(stem)
    });
    // Ctrl-C and SIGTERM (what batch schedulers send) stop the run after its current step,
    // outputs written; each has its own status and exit code.
    let stop = StopRequest::default();
    for (signal, why) in [
        (signal_hook::consts::SIGINT, StopRequest::INTERRUPT),
        (signal_hook::consts::SIGTERM, StopRequest::TERMINATE),
    ] {
        if let Err(e) = signal_hook::flag::register_usize(signal, stop.0.clone(), why) {
            eprintln!("warning: cannot handle signal {signal}: {e}");
        }
    }
    let terminal = std::io::stderr().is_terminal() && !quiet;
    let filling =
        ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} steps  {msg}  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    let runs =
        ProgressStyle::with_template("{bar:40.cyan/blue} {pos}/{len} runs  {msg}  ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    let counting = ProgressStyle::with_template("{spinner} {pos} steps  {msg}  (until the peak)")
        .unwrap_or_else(|_| ProgressStyle::default_spinner());
    let bar = terminal.then(|| {
        let b = ProgressBar::new(1);
        b.set_style(filling.clone());
        b
    });
    let last_log = Mutex::new(Instant::now());
    let report = |p: &Progress| {
        if let Some(b) = &bar {
            // a length that is only a guess (a lab test before its peak) shows as a count
            let style = match (p.unit, p.estimated) {
                ("runs", _) => &runs,
                (_, true) => &counting,
                _ => &filling,
            };
            b.set_style(style.clone());
            b.set_length(p.total_steps);
            b.set_position(p.step);
            b.set_message(if p.unit == "runs" {
                format!("stage {}", p.stage)
            } else {
                format!("t = {:.4e} s  {:.0} steps/s", p.time, p.steps_per_s)
            });
        } else if !quiet {
            let mut l = last_log.lock().unwrap_or_else(|e| e.into_inner());
            if l.elapsed().as_secs_f64() > 5.0 {
                *l = Instant::now();
                if p.unit == "runs" {
                    eprintln!(
                        "run {}/{}  stage {}  {:.0} s",
                        p.step, p.total_steps, p.stage, p.time
                    );
                } else if p.estimated {
                    eprintln!(
                        "step {}  t = {:.4e} s  {:.0} steps/s  (length known after the peak)",
                        p.step, p.time, p.steps_per_s
                    );
                } else {
                    eprintln!(
                        "step {}/{}  t = {:.4e} s  {:.0} steps/s  ETA {:.0} s",
                        p.step, p.total_steps, p.time, p.steps_per_s, p.eta_s
                    );
                }
            }
        }
    };
    if let Some(c) = ranks.as_ref().filter(|_| !quiet) {
        eprintln!("split among {} processes", c.size());
    }
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        progress: Some(&report),
        stop: stop.clone(),
        resume,
        ranks,
    };
    if resume && !quiet {
        let dir = lithos::io::checkpoint::dir_of(&out_dir);
        if let Some(step) = lithos::io::checkpoint::newest_step(&dir) {
            eprintln!(
                "resuming from the checkpoint of step {step} in {}",
                dir.display()
            );
        }
    }
    let result = run_case_file(case, &opts);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match result {
        Ok(s) => {
            for n in s["notes"]
                .as_array()
                .into_iter()
                .flatten()
                .filter(|_| speaks)
            {
                eprintln!("note: {}", n.as_str().unwrap_or_default());
            }
            if !quiet {
                eprintln!(
                    "{}: {}, {:.2} s -> {}",
                    s["status"].as_str().unwrap_or(""),
                    headline(&s),
                    s["wall_time_s"].as_f64().unwrap_or(0.0),
                    out_dir.display()
                );
            }
            match stop.0.load(Ordering::Relaxed) {
                StopRequest::INTERRUPT => 130,
                StopRequest::TERMINATE => 143,
                _ => 0,
            }
        }
        Err(e) => {
            if speaks {
                eprintln!("error: {e}");
            }
            e.exit_code()
        }
    }
}

fn bench(
    data: Option<&Path>,
    workloads: &str,
    steps: Option<u64>,
    repeat: usize,
    ranks: Option<&Arc<dyn lithos::distributed::comm::Comm>>,
) -> i32 {
    let mut code = 0;
    // rank 0 speaks for all (each has the same figures)
    let speaks = ranks.is_none_or(|c| c.rank() == 0);
    for w in workloads
        .split(',')
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
    {
        match lithos::bench::run_workload_on(data, w, steps, repeat.max(1), ranks) {
            Ok(r) if speaks => println!("{}", serde_json::to_string(&r).unwrap_or_default()),
            Ok(_) => {}
            Err(e) => {
                if speaks {
                    eprintln!("error: {w}: {e}");
                }
                code = 2;
            }
        }
    }
    code
}

/// `lithos compare-cuts`: the runs' cutting forces on one picture.
fn compare_cuts(runs: &[String], tool: &str, out: &Path, unit: &str) -> i32 {
    let runs: Vec<(String, PathBuf)> = runs
        .iter()
        .map(|r| match r.split_once('=') {
            Some((label, dir)) => (label.to_string(), PathBuf::from(dir)),
            None => (r.clone(), PathBuf::from(r)),
        })
        .collect();
    let unit = format!("cutting force ({unit})");
    match lithos::run::cutting::compare_plot(&runs, tool, &unit, out) {
        Ok(()) => {
            println!("wrote {}", out.display());
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}
