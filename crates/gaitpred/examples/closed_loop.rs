//! Robustness of the closed loop (docs/simulation.md): for each prediction directory, the
//! strides walked of 10 and the joint-angle RMS per stride, then the largest push (horizontal
//! impulse on the trunk at the midpoint of the right foot's longest contact in stride 3) and
//! the largest ground step (up and down, at the hip's position at the start of stride 3) after
//! which the model still completes stride 5, found by bisection.
//!
//! `cargo run --release -p gaitpred --example closed_loop -- DIR... [--controller pd]
//!  [--w angle,translation,angular_speed,linear_speed,fiber,activation,excitation] [--quick]`
//! (`--quick`: only the 10-stride runs).
use contact::GroundStep;
use gaitpred::lqr::LqrWeights;
use gaitpred::model::{paper_model, GaitModel};
use gaitpred::results::{read_trajectory, result_files, Trajectory};
use gaitpred::simulate::{simulate, simulate_plant_observed, Controller, Push, SimulateOptions};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut dirs = Vec::new();
    let mut base = SimulateOptions {
        closed_loop: true,
        ..Default::default()
    };
    let mut quick = false;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--w" => {
                let v: Vec<f64> = args[i + 1].split(',').map(|s| s.parse().unwrap()).collect();
                base.lqr = LqrWeights::from_scales(&v).unwrap();
                i += 1;
            }
            "--controller" => {
                base.controller = if args[i + 1] == "pd" {
                    Controller::Pd
                } else {
                    Controller::Lqr
                };
                i += 1;
            }
            "--quick" => quick = true,
            d => dirs.push(std::path::PathBuf::from(d)),
        }
        i += 1;
    }
    for d in dirs {
        let (csv, g) = result_files(&d);
        let model = paper_model(g.expect("a summary.json with the gravity")).unwrap();
        let tr = read_trajectory(&model, &csv).unwrap();
        let t = std::time::Instant::now();
        let sim = simulate(
            &model,
            &tr,
            &SimulateOptions {
                strides: 10,
                ..base.clone()
            },
        )
        .unwrap();
        let s = &sim.summary;
        let rms: Vec<f64> = s.deviation.iter().map(|c| c.joint_rms_all_deg).collect();
        let pooled = (rms.iter().map(|r| r * r).sum::<f64>() / rms.len() as f64).sqrt();
        let rho = s
            .lqr
            .as_ref()
            .map_or(f64::NAN, |l| l.closed_loop_spectral_radius);
        println!(
            "{}: {} strides of 10, RMS per stride {:.2}-{:.2} deg (pooled {pooled:.2}), \
             spectral radius {rho:.3}, {:.1} s",
            d.display(),
            s.strides_completed,
            rms.iter().copied().fold(f64::INFINITY, f64::min),
            rms.iter().copied().fold(0.0, f64::max),
            t.elapsed().as_secs_f64()
        );
        if quick {
            continue;
        }
        let period = tr.times[tr.times.len() - 1] - tr.times[0];
        let at = 2.0 * period + mid_stance(&model, &tr);
        let walks_push = |imp: f64| {
            let o = SimulateOptions {
                strides: 5,
                push: Some(Push {
                    impulse_n_s: imp,
                    at_s: at,
                }),
                ..base.clone()
            };
            simulate(&model, &tr, &o).unwrap().summary.strides_completed == 5
        };
        let x_at = tr.states[0][0] + 2.0 * (tr.states[tr.states.len() - 1][0] - tr.states[0][0]);
        let walks_step = |h: f64| {
            let ground = GroundStep::new(model.contact.clone(), h, x_at, 0.02).unwrap();
            let plant =
                GaitModel::new(model.skeleton.clone(), model.leg_muscles.clone(), ground).unwrap();
            let o = SimulateOptions {
                strides: 5,
                ..base.clone()
            };
            simulate_plant_observed(&model, &plant, &tr, &o, &mut |_, _| false)
                .unwrap()
                .summary
                .strides_completed
                == 5
        };
        println!(
            "  push at {at:.3} s: forward {:.1} N s, backward {:.1} N s; ground step at {x_at:.2} m: \
             up {:.1} mm, down {:.1} mm",
            largest(&walks_push, 1.0, 0.5, 80.0),
            largest(&|v| walks_push(-v), 1.0, 0.5, 80.0),
            1e3 * largest(&walks_step, 0.002, 0.001, 0.1),
            1e3 * largest(&|v| walks_step(-v), 0.002, 0.001, 0.1),
        );
    }
}

/// The largest `v` in `[0, max]` (to `tol`) for which `ok(v)`, assuming `ok` holds below some
/// threshold: doubling from `first`, then bisection. 0 if `ok(first)` fails.
fn largest(ok: &dyn Fn(f64) -> bool, first: f64, tol: f64, max: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, first);
    while ok(hi) {
        lo = hi;
        hi *= 2.0;
        if hi > max {
            return lo;
        }
    }
    while hi - lo > tol {
        let m = 0.5 * (lo + hi);
        if ok(m) {
            lo = m;
        } else {
            hi = m;
        }
    }
    lo
}

/// Midpoint (s, from the cycle start) of the right foot's longest contact (vertical force above
/// 5 % of body weight) in the prediction.
fn mid_stance(model: &GaitModel, tr: &Trajectory) -> f64 {
    let n = model.layout().n_dof;
    let bw = model.body_weight_n();
    let on: Vec<bool> = tr
        .states
        .iter()
        .map(|x| model.foot_forces(&x[..n], &x[n..2 * n])[0].total[1] > 0.05 * bw)
        .collect();
    let m = on.len() - 1; // periodic: row m is row 0
    let (mut best, mut best_len) = (0, 0);
    for start in 0..m {
        if on[start] && !on[(start + m - 1) % m] {
            let len = (0..m).take_while(|k| on[(start + k) % m]).count();
            if len > best_len {
                best = start;
                best_len = len;
            }
        }
    }
    let dt = tr.times[1] - tr.times[0];
    ((best as f64 + 0.5 * best_len as f64) * dt) % (tr.times[m] - tr.times[0])
}
