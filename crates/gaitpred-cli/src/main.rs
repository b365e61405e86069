//! The `gaitpred` command line.

use clap::{Parser, Subcommand};
use gait::report::ModelReport;
use gait::{paper_model, Gravity};
use gaitpred::predict::{solve_half_cycle, PredictOptions, Progress};
use gaitpred::results::{load_guess, read_trajectory, result_files, write_outputs};
use gaitpred::simulate::{figure_cycles, simulate, write_simulation, Outcome, SimulateOptions};
use std::path::PathBuf;
use std::process::ExitCode;

/// Predict human gait from a muscle-driven model (Wang et al.; van den Bogert's gait2d).
#[derive(Parser)]
#[command(name = "gaitpred", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// `--hessian` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum HessianArg {
    Exact,
    Fallback,
    Convexified,
    Bfgs,
}

impl HessianArg {
    fn mode(self) -> collocation::HessianMode {
        match self {
            HessianArg::Exact => collocation::HessianMode::Exact,
            HessianArg::Fallback => collocation::HessianMode::FALLBACK,
            HessianArg::Convexified => collocation::HessianMode::Convexified,
            HessianArg::Bfgs => collocation::HessianMode::PartitionedBfgs,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Print the built-in model: segments (mass, length, CM, inertia), total mass, the 16 muscles
    /// with Table 2 parameters, standing muscle-tendon lengths and moment arms, contact points.
    Model {
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
        /// Gravity: `earth` (9.81), `moon` (1.62), `mars` (3.71) or a number in m/s^2.
        #[arg(long, default_value = "earth", allow_hyphen_values = true)]
        gravity: Gravity,
    },
    /// Predict a periodic, left/right-symmetric gait that minimises muscle effort (paper
    /// section 3.2, Eq. 35) at a prescribed speed and gravity. Writes trajectory.csv,
    /// summary.json and figures (SVG, PNG) into --out; see docs/outputs.md. The default run is
    /// the paper's headline case: 1.1 m/s at lunar gravity, 100 nodes. Exit status 0 if the
    /// solver converged (or stopped at acceptable tolerances), 2 if it failed (outputs of its
    /// best iterate are still written), 1 on bad input.
    Predict {
        /// Average walking speed (m/s), in (0, 5].
        #[arg(long, default_value_t = 1.1, allow_hyphen_values = true)]
        speed: f64,
        /// Gravity: `earth` (9.81), `moon` (1.62), `mars` (3.71) or a number in m/s^2.
        #[arg(long, default_value = "moon", allow_hyphen_values = true)]
        gravity: Gravity,
        /// Collocation intervals over the full gait cycle (even; a half cycle is solved).
        #[arg(long, default_value_t = 100)]
        nodes: usize,
        /// Exponent of the activations in the objective (2 in the paper's Eq. 35).
        #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
        exponent: f64,
        /// Output directory (created if needed).
        #[arg(long, default_value = "out/predict")]
        out: std::path::PathBuf,
        /// Initial guess: a directory (or trajectory.csv) of a previous result to warm-start from
        /// (it is interpolated to --nodes); without it, the built-in sketch.
        #[arg(long)]
        guess: Option<PathBuf>,
        /// Solver tolerance on the scaled optimality error.
        #[arg(long, default_value_t = 1e-6, allow_hyphen_values = true)]
        tol: f64,
        /// Solver tolerance on the constraint violation (N, N m, rad/s, 1/s).
        #[arg(long, default_value_t = 1e-4, allow_hyphen_values = true)]
        constr_tol: f64,
        /// Wall-clock limit of the whole prediction (s); the best iterate is written with status
        /// `time limit`.
        #[arg(long, allow_hyphen_values = true)]
        time_limit: Option<f64>,
        /// Iteration limit per solve stage (coarse start and full problem).
        #[arg(long, default_value_t = 3000)]
        max_iter: usize,
        /// Second derivatives: `exact` (shifted where its inertia is wrong), `fallback` (exact,
        /// convexified where it would need a large shift; the default), `convexified`
        /// (throughout), `bfgs` (partitioned quasi-Newton). See docs/collocation.md.
        #[arg(long, value_enum, default_value_t = HessianArg::Fallback)]
        hessian: HessianArg,
        /// Lower bound of the excitations (the paper's Eq. 32 has 0); a positive floor, e.g. the
        /// muscle model's minimum activation 0.01, removes the degenerate bounds of inactive
        /// muscles (docs/prediction.md).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        min_excitation: f64,
        /// Intervals of the coarse first solve from the built-in guess (0: none).
        #[arg(long, default_value_t = 24)]
        coarse_nodes: usize,
        /// Perturb the built-in guess with this random seed (robustness studies).
        #[arg(long)]
        perturb_seed: Option<u64>,
        /// Do not draw figures.
        #[arg(long)]
        no_figures: bool,
        /// No progress lines.
        #[arg(long)]
        quiet: bool,
    },
    /// Drive the model forward with a prediction's excitations (paper section 3.3), from its
    /// initial state, over one or more cycles; BDF2 with a fixed step. Writes trajectory.csv
    /// (same columns as predict), summary.json (integration statistics, strides walked,
    /// deviation from the prediction per cycle) and figures with the prediction overlaid.
    /// See docs/simulation.md.
    Simulate {
        /// A prediction's output directory, or its trajectory.csv.
        results: std::path::PathBuf,
        /// Gait cycles to simulate.
        #[arg(long, default_value_t = 1)]
        strides: usize,
        /// Output directory.
        #[arg(long, default_value = "out/simulate")]
        out: std::path::PathBuf,
        /// Add joint feedback (--kp, --kd) to the predicted excitations.
        #[arg(long)]
        closed_loop: bool,
        /// Feedback gain on joint-angle errors (excitation per rad).
        #[arg(long, default_value_t = 5.0)]
        kp: f64,
        /// Feedback gain on joint-speed errors (excitation per rad/s).
        #[arg(long, default_value_t = 0.2)]
        kd: f64,
        /// Factor on the trunk-angle error, added to the hip errors of the loaded legs.
        #[arg(long, default_value_t = 10.0)]
        trunk_gain: f64,
        /// Foot placement: swing-hip gain on the excess of the centre of mass ahead of the stance
        /// ankle (rad/m).
        #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
        cd: f64,
        /// Foot placement: swing-hip gain on the excess forward speed (rad per m/s).
        #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
        cv: f64,
        /// Integration step (s).
        #[arg(long, default_value_t = 1e-3)]
        step: f64,
        /// Gravity of the model (must match the prediction's): earth, moon, mars or m/s^2.
        /// Default: read from the prediction's summary.json, else earth.
        #[arg(long, allow_hyphen_values = true)]
        gravity: Option<Gravity>,
        /// Do not draw figures.
        #[arg(long)]
        no_figures: bool,
    },
}

fn run(cli: Cli) -> Result<ExitCode, String> {
    match cli.command {
        Command::Model { json, gravity } => {
            let model = paper_model(gravity.m_s2()).map_err(|e| e.to_string())?;
            let report = ModelReport::new(&model);
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?
                );
            } else {
                print!("{}", report.to_text());
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Predict {
            speed,
            gravity,
            nodes,
            exponent,
            out,
            guess,
            tol,
            constr_tol,
            time_limit,
            max_iter,
            no_figures,
            quiet,
            hessian,
            min_excitation,
            coarse_nodes,
            perturb_seed,
        } => {
            let g = gravity.m_s2();
            let opts = PredictOptions {
                speed_m_s: speed,
                gravity_m_s2: g,
                nodes,
                exponent,
                tolerance: tol,
                constraint_tolerance: constr_tol,
                time_limit_s: time_limit.unwrap_or(f64::INFINITY),
                max_iterations: max_iter,
                hessian: hessian.mode(),
                min_excitation,
                coarse_nodes,
                guess_seed: perturb_seed,
                ..PredictOptions::default()
            };
            opts.validate().map_err(|e| e.to_string())?;
            let model = paper_model(g).map_err(|e| e.to_string())?;
            let initial = match &guess {
                None => None,
                Some(p) => Some(load_guess(&model, p).map_err(|e| format!("--guess: {e}"))?),
            };
            if !quiet {
                eprintln!(
                    "predicting: {speed} m/s, g = {g} m/s^2, {nodes} nodes, exponent {exponent}, guess {}",
                    guess.as_ref().map_or("built-in".to_string(), |p| p.display().to_string())
                );
            }
            let mut progress = Progress { every: 10, quiet };
            let half = solve_half_cycle(&model, &opts, initial, &mut progress)
                .map_err(|e| e.to_string())?;
            let written = write_outputs(&model, &half, &out).map_err(|e| e.to_string())?;
            if !no_figures {
                gaitpred_plot::save_all(&model, &out, &written.cycle, &written.derived, None)
                    .map_err(|e| format!("figures in {}: {e}", out.display()))?;
            }
            let summary = written.summary;
            out_text(&format!(
                "{}outputs: {}\n",
                summary.to_text(),
                out.display()
            ));
            // 2: no usable prediction (the best iterate is written all the same)
            Ok(if !summary.status.is_success() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            })
        }
        Command::Simulate {
            results,
            strides,
            out,
            closed_loop,
            kp,
            kd,
            trunk_gain,
            cd,
            cv,
            step,
            gravity,
            no_figures,
        } => {
            let (csv, recorded) = result_files(&results);
            let g = match gravity {
                Some(g) => g.m_s2(),
                None => recorded.unwrap_or(Gravity::Earth.m_s2()),
            };
            let model = paper_model(g).map_err(|e| e.to_string())?;
            let tr = read_trajectory(&model, &csv).map_err(|e| e.to_string())?;
            let opts = SimulateOptions {
                strides,
                step_s: step,
                closed_loop,
                kp_per_rad: kp,
                kd_per_rad_s: kd,
                trunk_gain,
                placement: [cd, cv],
                ..SimulateOptions::default()
            };
            let sim = simulate(&model, &tr, &opts).map_err(|e| e.to_string())?;
            write_simulation(&model, &sim, &out).map_err(|e| e.to_string())?;
            if !no_figures {
                if let Some([(first, d), (pred, dp)]) = figure_cycles(&model, &sim, &tr) {
                    gaitpred_plot::save_all(
                        &model,
                        &out,
                        &first,
                        &d,
                        Some(("prediction", &pred, &dp)),
                    )
                    .map_err(|e| format!("figures in {}: {e}", out.display()))?;
                }
            }
            out_text(&format!(
                "{}outputs: {}\n",
                sim.summary.to_text(),
                out.display()
            ));
            Ok(if sim.summary.outcome == Outcome::IntegrationFailure {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            })
        }
    }
}

/// Prints to stdout, ignoring a closed pipe (e.g. `| head`) instead of panicking.
fn out_text(s: &str) {
    use std::io::Write;
    let _ = std::io::stdout().write_all(s.as_bytes());
}

fn main() -> ExitCode {
    // Bad input, whether clap or the library finds it, exits with 1 (2 is a failed solve);
    // --help and --version exit with 0.
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::FAILURE
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
