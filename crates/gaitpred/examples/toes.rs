//! A prediction with the foot with toes (`gait::model::toes_model`): writes trajectory.csv and
//! summary.json (as `gaitpred predict` does, without figures or OpenSim files) into DIR.
//!
//! Run: `cargo run --release -p gaitpred --example toes -- DIR [speed] [nodes] [objective|realistic]`
//! e.g. `... -- out/toes 1.3 100 realistic` (Earth gravity; the objective as for
//! `gaitpred predict --objective`, or `realistic` for the preset's objective; the model is the
//! foot with toes without the preset's model changes of 2026-12-25, which
//! `gaitpred::predict::realistic_model` has). With `PAPER_FIRST=1` in the
//! environment a given objective is solved from the paper's optimum, as the preset is; with
//! `ACHILLES_STRAIN=S` the gastrocnemius and soleus tendons reach `F_max` at strain `S`
//! (default 0.04) instead; with `JOINT_DAMPING=B` the hip, knee and ankle have the passive
//! damping `B` (N m s/rad; gait2de's 1 by default) instead; with `GUESS=DIR` the solve starts from the result in DIR (and
//! solves the given objective directly); `SEED=S` starts from the
//! built-in guess perturbed as by `--perturb-seed S`; `PROGRESS=1` prints the solver's progress to stderr.
use collocation::NoObserver;
use gaitpred::goals::GoalSpec;
use gaitpred::predict::{realistic_goals, solve_half_cycle, PredictOptions};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::PathBuf::from(
        args.get(1)
            .expect("usage: toes DIR [speed] [nodes] [objective]"),
    );
    let speed: f64 = args.get(2).map_or(1.1, |s| s.parse().expect("speed"));
    let nodes: usize = args.get(3).map_or(100, |s| s.parse().expect("nodes"));
    let (goals, paper_first, max_grf) = match args.get(4).map(String::as_str) {
        None => (Vec::new(), false, None),
        Some("realistic") => (
            realistic_goals(),
            true,
            Some(gaitpred::predict::REALISTIC_MAX_VERTICAL_GRF_BW),
        ),
        Some(text) => (
            GoalSpec::parse_list(text).expect("objective"),
            std::env::var("PAPER_FIRST").is_ok_and(|v| v == "1"),
            std::env::var("MAX_GRF")
                .ok()
                .map(|v| v.parse().expect("MAX_GRF: a number")),
        ),
    };
    let mut model = gait::model::toes_model(lowlimb_dyn::EARTH_GRAVITY).expect("model");
    if let Ok(v) = std::env::var("ACHILLES_STRAIN") {
        let strain: f64 = v.parse().expect("ACHILLES_STRAIN: a number");
        for m in model.leg_muscles.iter_mut() {
            if matches!(m.muscle.params().name.as_str(), "gastrocnemius" | "soleus") {
                let p = musculo_core::HillParams {
                    tendon_strain_at_fmax: strain,
                    ..m.muscle.params().clone()
                };
                m.muscle = musculo_core::HillMuscle::new(p).expect("ACHILLES_STRAIN");
            }
        }
    }
    if let Ok(v) = std::env::var("JOINT_DAMPING") {
        let damping = gait::JointOverride {
            param: gait::JointParam::Damping,
            value: v.parse().expect("JOINT_DAMPING: a number"),
        };
        model = model
            .with_joint_overrides(&[damping])
            .expect("JOINT_DAMPING");
    }
    let opts = PredictOptions {
        speed_m_s: speed,
        gravity_m_s2: lowlimb_dyn::EARTH_GRAVITY,
        nodes,
        goals,
        paper_first,
        max_vertical_grf_bw: max_grf,
        guess_seed: std::env::var("SEED")
            .ok()
            .map(|v| v.parse().expect("SEED: a whole number")),
        coarse_nodes: std::env::var("COARSE").map_or(PredictOptions::default().coarse_nodes, |v| {
            v.parse().expect("COARSE")
        }),
        ..PredictOptions::default()
    };
    // GUESS=DIR: start from a result (then straight on the given objective)
    let (guess, opts) = match std::env::var("GUESS") {
        Err(_) => (None, opts),
        Ok(dir) => (
            Some(
                gaitpred::results::load_guess(&model, dir.as_ref(), opts.symmetry).expect("GUESS"),
            ),
            PredictOptions {
                paper_first: false,
                ..opts
            },
        ),
    };
    let t = std::time::Instant::now();
    let half = if std::env::var("PROGRESS").is_ok_and(|v| v == "1") {
        let mut progress = gaitpred::predict::Progress {
            every: 10,
            quiet: false,
            stop: None,
        };
        solve_half_cycle(&model, &opts, guess, &mut progress)
    } else {
        solve_half_cycle(&model, &opts, guess, &mut NoObserver)
    }
    .expect("solve");
    let written = gaitpred::results::write_outputs(&model, &half, &dir, None).expect("write");
    println!("{}", written.summary.to_text());
    println!(
        "wall time {:.1} s, outputs {}",
        t.elapsed().as_secs_f64(),
        dir.display()
    );
}
