//! Objectives as goals: the parser's named errors; the metabolic goal's exact first and second
//! derivatives (through the implicit fibre velocity) against finite differences on gait
//! states, with either recruitment signal; the recruitment by the activation, and the concave
//! curvature in the excitation it avoids, against Bhargava's equations by hand; `effort=1` as a goal is the paper's problem (the same optimum as the built-in Eq. 35
//! path); a CI-sized prediction with the metabolic goal converges; the acceleration goal is the
//! discrete motion's acceleration.

use gaitpred::goals::{GoalKind, GoalSpec, MetabolicGoal, Per};
use gaitpred::model::paper_model;
use gaitpred::predict::{builtin_guess, solve_half_cycle, PredictOptions};
use num_dual::{Dual64, HyperDual64};

/// The largest summed vertical ground reaction force (body weights) over `states`.
fn peak_vertical_grf_bw<S, M, P, C>(model: &gait::GaitModel<S, M, P, C>, states: &[Vec<f64>]) -> f64
where
    S: lowlimb_dyn::Skeleton,
    M: musculo_core::Muscle,
    P: musculo_core::MusclePath,
    C: contact::ContactModel,
{
    let n = model.layout().n_dof;
    states
        .iter()
        .map(|x| model.vertical_grf_bw(&x[..n], &x[n..2 * n]))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Stance knee flexion: the largest knee flexion (deg) of a leg while it carries at least
/// 0.8 BW, over `states`.
fn stance_knee_deg<S, M, P, C>(model: &gait::GaitModel<S, M, P, C>, states: &[Vec<f64>]) -> f64
where
    S: lowlimb_dyn::Skeleton,
    M: musculo_core::Muscle,
    P: musculo_core::MusclePath,
    C: contact::ContactModel,
{
    let n = model.layout().n_dof;
    let bw = model.body_weight_n();
    let mut best = f64::NEG_INFINITY;
    for x in states {
        let f = model.foot_forces(&x[..n], &x[n..2 * n]);
        for (leg, ff) in model.layout().legs.iter().zip(&f) {
            if ff.total[1] >= 0.8 * bw {
                best = best.max(x[leg.knee].to_degrees());
            }
        }
    }
    best
}

/// `x` as duals with the derivative seeded in entry `j`.
fn seed_dual(x: &[f64], j: usize) -> Vec<Dual64> {
    x.iter()
        .enumerate()
        .map(|(c, &v)| {
            if c == j {
                Dual64::from(v).derivative()
            } else {
                Dual64::from(v)
            }
        })
        .collect()
}

/// `x` as hyper-duals with both derivatives seeded in entry `j` (the second derivative along
/// it).
fn seed_hyper(x: &[f64], j: usize) -> Vec<HyperDual64> {
    x.iter()
        .enumerate()
        .map(|(c, &v)| {
            if c == j {
                HyperDual64::from(v).derivative1().derivative2()
            } else {
                HyperDual64::from(v)
            }
        })
        .collect()
}

#[test]
fn objective_lists_parse_or_name_the_bad_term() {
    let g = GoalSpec::parse_list("effort=1, metabolic=0.01/distance,passive=2/duration").unwrap();
    assert_eq!(g.len(), 3);
    assert_eq!(g[0].kind, GoalKind::Effort { exponent: 2.0 });
    assert_eq!(
        (g[1].kind, g[1].weight, g[1].per),
        (GoalKind::Metabolic, 0.01, Per::Distance)
    );
    assert_eq!(g[2].per, Per::Duration);
    let a = GoalSpec::parse_list("acceleration=1e-5").unwrap();
    assert_eq!((a[0].kind, a[0].weight), (GoalKind::Acceleration, 1e-5));
    assert_eq!(GoalSpec::parse_list(&a[0].to_text()).unwrap(), a);
    let e3 = GoalSpec::parse_list("effort^3=0.5").unwrap();
    assert_eq!(e3[0].kind, GoalKind::Effort { exponent: 3.0 });
    assert_eq!(GoalSpec::parse_list(&e3[0].to_text()).unwrap(), e3);
    for (text, word) in [
        ("metabolism=1", "unknown goal"),
        ("metabolic", "name=weight"),
        ("metabolic=x", "not a number"),
        ("metabolic=-1", "non-negative"),
        ("metabolic=1/stride", "divisor"),
        ("effort^0.5=1", "exponent"),
        ("passive^2=1", "only effort"),
        ("acceleration^2=1", "only effort"),
        ("effort=1,,passive=1", "empty term"),
        ("effort=1,effort^3=1", "twice"),
    ] {
        let e = GoalSpec::parse_list(text).unwrap_err().to_string();
        assert!(e.contains(word), "{text}: {e}");
        assert!(e.contains("objective"), "{text}: {e}");
    }
}

#[test]
fn metabolic_goal_derivatives_match_finite_differences_on_gait_states() {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let guess = builtin_guess(&model, &opts).unwrap();
    let l = model.layout().clone();
    // both recruitments: by the activation, the activation's derivatives carry the recruitment's
    for goal in [
        MetabolicGoal::new(&model).unwrap(),
        MetabolicGoal::new(&model)
            .unwrap()
            .with_recruitment(gaitpred::goals::Recruitment::Activation),
    ] {
        for k in [2, 7] {
            let x = guess.states[k].clone();
            let u: Vec<f64> = (0..l.n_muscles()).map(|i| 0.1 + 0.05 * i as f64).collect();
            for i in [0, 4, 6, 12] {
                let deps: Vec<usize> = l
                    .angles_of(i)
                    .into_iter()
                    .chain([l.lce() + i, l.act() + i])
                    .collect();
                let f = |x: &[f64], u: &[f64]| goal.muscle_rates(i, x, u).unwrap().total;
                for &j in &deps {
                    let xd = seed_dual(&x, j);
                    let ud: Vec<Dual64> = u.iter().map(|&v| Dual64::from(v)).collect();
                    let exact = goal.muscle_rates(i, &xd, &ud).unwrap().total.eps;
                    let h = 1e-6;
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[j] += h;
                    xm[j] -= h;
                    let fd = (f(&xp, &u) - f(&xm, &u)) / (2.0 * h);
                    assert!(
                        (exact - fd).abs() < 1e-4 * (1.0 + exact.abs()),
                        "node {k} muscle {i} input {j}: {exact} vs {fd}"
                    );
                    // second derivative along the same input
                    let xh = seed_hyper(&x, j);
                    let uh: Vec<HyperDual64> = u.iter().map(|&v| HyperDual64::from(v)).collect();
                    let second = goal.muscle_rates(i, &xh, &uh).unwrap().total.eps1eps2;
                    let h2 = 1e-5;
                    let (mut xp, mut xm) = (x.clone(), x.clone());
                    xp[j] += h2;
                    xm[j] -= h2;
                    let fd2 = (f(&xp, &u) - 2.0 * f(&x, &u) + f(&xm, &u)) / (h2 * h2);
                    assert!(
                        (second - fd2).abs() < 2e-3 * (1.0 + second.abs()),
                        "node {k} muscle {i} input {j}: second {second} vs {fd2}"
                    );
                }
            }
        }
    }
}

/// `metabolic_activation` is the metabolic rate with the activation in the excitation's place
/// (to the bit, whatever the excitations), and the curvature it removes is real: with the
/// excitation recruiting, the rate's second derivative in a high excitation is negative and
/// equals Bhargava et al. 2004's activation and maintenance heat (Eq. 3-4 and their constants)
/// differentiated twice by hand.
#[test]
fn metabolic_activation_recruits_by_activation_where_the_excitation_makes_the_cost_concave() {
    use gaitpred::goals::Recruitment;
    use musculo_core::metabolics::{muscle_mass_kg, slow_twitch_fraction};
    let model = paper_model(9.81).unwrap();
    let by_u = MetabolicGoal::new(&model).unwrap();
    assert_eq!(by_u.recruitment(), Recruitment::Excitation);
    let by_a = MetabolicGoal::new(&model)
        .unwrap()
        .with_recruitment(Recruitment::Activation);
    let spec = GoalSpec::parse_list("metabolic_activation=1/distance").unwrap();
    assert_eq!(spec[0].kind, GoalKind::MetabolicActivation);
    assert_eq!(spec[0].to_text(), "metabolic_activation=1/distance");
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let guess = builtin_guess(&model, &opts).unwrap();
    let l = model.layout().clone();
    let nm = l.n_muscles();
    let pi2 = std::f64::consts::FRAC_PI_2;
    let mut tested = 0;
    for k in [2, 6, 10] {
        let x = guess.states[k].clone();
        let u1: Vec<f64> = (0..nm).map(|i| 0.9 - 0.04 * i as f64).collect();
        let u2 = vec![0.0; nm];
        let ua: Vec<f64> = (0..nm).map(|i| x[l.act() + i]).collect();
        for i in 0..nm {
            // OpenSim's L(l), by hand, away from its kinks (where the smoothing acts)
            let lce = x[l.lce() + i];
            let length = match lce {
                v if v < 0.45 => 0.5,
                v if (0.55..0.95).contains(&v) => v,
                v if (1.05..1.45).contains(&v) => 3.0 - 2.0 * v,
                v if v > 1.55 => 0.0,
                _ => continue,
            };
            tested += 1;
            let with_a = by_a.muscle_rates(i, &x, &u1).unwrap().total;
            assert_eq!(with_a, by_a.muscle_rates(i, &x, &u2).unwrap().total);
            assert_eq!(with_a, by_u.muscle_rates(i, &x, &ua).unwrap().total);
            assert_ne!(with_a, by_u.muscle_rates(i, &x, &u1).unwrap().total);
            // d2E/du2 at u = 0.9 by hyper-dual numbers, and by hand
            let uh: Vec<HyperDual64> = (0..nm)
                .map(|c| {
                    let v = HyperDual64::from(0.9);
                    if c == i {
                        v.derivative1().derivative2()
                    } else {
                        v
                    }
                })
                .collect();
            let xh: Vec<HyperDual64> = x.iter().map(|&v| HyperDual64::from(v)).collect();
            let second = by_u.muscle_rates(i, &xh, &uh).unwrap().total.eps1eps2;
            let m = &model.muscle(i).muscle;
            use musculo_core::Muscle;
            let mass = muscle_mass_kg(m.max_isometric_force_n(), m.optimal_fiber_length_m());
            let fst = slow_twitch_fraction(m.name()).unwrap();
            let (s, c) = (pi2 * 0.9).sin_cos();
            let by_hand = mass
                * pi2
                * pi2
                * (-(40.0 + 74.0 * length) * fst * s + (133.0 + 111.0 * length) * (1.0 - fst) * c);
            assert!(by_hand < 0.0, "muscle {i}: {by_hand}");
            assert!(
                (second - by_hand).abs() < 1e-3 * by_hand.abs(),
                "node {k} muscle {i}: d2E/du2 {second} W against {by_hand} W by hand"
            );
            let second_a = by_a.muscle_rates(i, &xh, &uh).unwrap().total.eps1eps2;
            assert_eq!(second_a, 0.0, "muscle {i}");
        }
    }
    assert!(tested >= 24, "only {tested} muscle states tested");
}

/// The goal path with `effort=1` builds the paper's problem: the same optimum as the
/// built-in Eq. 35 path (both from the built-in guess, 16 nodes).
#[test]
fn effort_as_a_goal_is_the_papers_problem() {
    let model = paper_model(9.81).unwrap();
    let base = PredictOptions {
        nodes: 16,
        coarse_nodes: 0,
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let a = solve_half_cycle(&model, &base, None, &mut collocation::NoObserver).unwrap();
    let goals = PredictOptions {
        goals: GoalSpec::parse_list("effort=1").unwrap(),
        ..base.clone()
    };
    let b = solve_half_cycle(&model, &goals, None, &mut collocation::NoObserver).unwrap();
    assert!(a.solution.status.is_success() && b.solution.status.is_success());
    let (ja, jb) = (a.solution.objective, b.solution.objective);
    assert!((ja - jb).abs() < 1e-9 * ja, "{ja} vs {jb}");
    assert_eq!(b.goal_values.len(), 1);
    assert!((b.goal_values[0].value - jb).abs() < 1e-9 * jb);
}

/// A 24-node prediction minimising the muscles' metabolic cost of transport converges, from
/// the paper's optimum as the `realistic` preset starts (`paper_first`); its goal value is a
/// cost of transport in the range of measured walking's muscle share (net metabolic cost of
/// walking at 1.1 m/s is about 2-2.5 J/(kg m), e.g. Ralston 1958). (From the built-in sketch
/// directly, the metabolic solve depends on its path: it converged in 516 iterations, and
/// failed after the goal's second derivatives were taken muscle by muscle, which changed them
/// by rounding only; docs/objectives.md.)
#[test]
fn a_metabolic_prediction_converges() {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes: 24,
        coarse_nodes: 0,
        gravity_m_s2: 9.81,
        goals: GoalSpec::parse_list("metabolic=0.01/distance").unwrap(),
        paper_first: true,
        ..PredictOptions::default()
    };
    let h = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    assert!(
        h.solution.status.is_success(),
        "{:?} after {} iterations",
        h.solution.status,
        h.solution.nlp.iterations
    );
    let cot = h.goal_values[0].value;
    eprintln!(
        "metabolic prediction: {} iterations, cost of transport {cot:.3} J/(kg m)",
        h.solution.nlp.iterations
    );
    assert!((0.5..4.0).contains(&cot), "cost of transport {cot}");
}

/// The preset's objective as docs/objectives.md and `realistic_goals`' docs write it for
/// `--objective` is the preset's goals.
#[test]
fn the_realistic_objective_as_text_is_the_presets_goals() {
    let text = "metabolic_activation=0.005173/distance,effort=1,activation_rate=0.005275";
    assert_eq!(
        GoalSpec::parse_list(text).unwrap(),
        gaitpred::predict::realistic_goals()
    );
}

/// The `realistic` preset (24 nodes, Earth, 1.1 m/s): the paper's problem is solved first and
/// the goals' problem (Falisse et al.'s three muscle terms) from its optimum under the impact
/// limit. The paper's optimum exceeds
/// the limit (its heel strike), so the limit is active; the preset's result converges, keeps
/// the summed vertical ground reaction force of every node at or below 1.5 body weights
/// (recomputed from its states by the contact model), and flexes the stance knee. It is solved
/// as `gaitpred predict --preset realistic` solves it, from two starts (decision 15 of
/// docs/prediction.md): at 24 nodes the built-in start alone is a knife-edge case whose path
/// (and success) changes with round-off or with the fallback's stall rule.
#[test]
fn the_realistic_preset_limits_the_impact_and_flexes_the_stance_knee() {
    use gaitpred::predict::REALISTIC_MAX_VERTICAL_GRF_BW as LIMIT;
    let base = PredictOptions {
        nodes: 24,
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let paper_model = paper_model(9.81).unwrap();
    let p = solve_half_cycle(&paper_model, &base, None, &mut collocation::NoObserver).unwrap();
    assert!(p.solution.status.is_success());
    let paper_peak = peak_vertical_grf_bw(&paper_model, &p.solution.states);
    assert!(paper_peak > LIMIT + 0.1, "paper's optimum: {paper_peak} BW");
    // the preset's model: the foot with toes with its sourced changes (docs/objectives.md,
    // "The realistic model"), whose knee range begins at 5 deg of flexion
    let model = gaitpred::predict::realistic_model(9.81).unwrap();
    let preset = PredictOptions {
        goals: gaitpred::predict::realistic_goals(),
        paper_first: true,
        max_vertical_grf_bw: Some(LIMIT),
        ..base
    };
    let (r, starts) = gaitpred::predict::solve_multistart(
        &model,
        &preset,
        gaitpred::predict::DEFAULT_STARTS,
        &mut collocation::NoObserver,
    )
    .unwrap();
    eprintln!("preset starts: {starts:?}");
    assert!(r.solution.status.is_success(), "{:?}", r.solution.status);
    assert!(r.stages.len() >= 2, "{:?}", r.stages);
    let preset_peak = peak_vertical_grf_bw(&model, &r.solution.states);
    assert!(preset_peak <= LIMIT + 1e-4, "preset: {preset_peak} BW");
    let paper_knee = stance_knee_deg(&paper_model, &p.solution.states);
    let flexion = stance_knee_deg(&model, &r.solution.states);
    eprintln!(
        "peak summed vertical GRF: paper's optimum {paper_peak:.2} BW, preset {preset_peak:.2} BW; \
         stance knee flexion: paper's optimum {paper_knee:.1} deg, preset {flexion:.1} deg; \
         cost of transport {:.4} J/(kg m)",
        r.goal_values[0].value
    );
    assert!(flexion > 5.0, "stance knee flexion {flexion} deg");
}

/// The acceleration goal, a running cost of the state rates: its value as the transcription
/// sums it (the solver's objective) equals its value recomputed from the solution's states
/// (`goal_values`), and matches the angles' second differences where the defect holds
/// (`(q_k - 2 q_{k-1} + q_{k-2}) / h^2`, a route that uses no speeds at all). Weighting it
/// lowers it against the effort-only optimum from the same start.
#[test]
fn acceleration_goal_is_the_discrete_motions_acceleration() {
    let model = paper_model(9.81).unwrap();
    let base = PredictOptions {
        nodes: 16,
        coarse_nodes: 0,
        gravity_m_s2: 9.81,
        goals: GoalSpec::parse_list("effort=1,acceleration=0").unwrap(),
        ..PredictOptions::default()
    };
    let a = solve_half_cycle(&model, &base, None, &mut collocation::NoObserver).unwrap();
    assert!(a.solution.status.is_success(), "{:?}", a.solution.status);
    let weighted = PredictOptions {
        goals: GoalSpec::parse_list("effort=1,acceleration=1e-5").unwrap(),
        ..base.clone()
    };
    let b = solve_half_cycle(&model, &weighted, None, &mut collocation::NoObserver).unwrap();
    assert!(b.solution.status.is_success(), "{:?}", b.solution.status);
    let sum: f64 = b.goal_values.iter().map(|g| g.weighted).sum();
    // The solver's objective (the reported one is Eq. 35 recomputed).
    let jb = b.solution.nlp.objective / weighted.objective_scale;
    assert!(
        (sum - jb).abs() < 1e-9 * jb,
        "goal values {sum} vs objective {jb}"
    );
    assert!(
        b.goal_values[1].value < a.goal_values[1].value,
        "weighted {} vs unweighted {}",
        b.goal_values[1].value,
        a.goal_values[1].value
    );
    // Second differences of the rotational coordinates (2..9 of the paper's skeleton).
    let s = &a.solution;
    let n = s.states.len() - 1;
    let h = s.duration / n as f64;
    let nd = 9;
    let mut mean = 0.0;
    let mut from_speeds = 0.0;
    for k in 2..=n {
        for j in 2..nd {
            let q2 = (s.states[k][j] - 2.0 * s.states[k - 1][j] + s.states[k - 2][j]) / (h * h);
            let v1 = (s.states[k][nd + j] - s.states[k - 1][nd + j]) / h;
            mean += q2 * q2;
            from_speeds += v1 * v1;
        }
    }
    assert!(
        (mean - from_speeds).abs() < 1e-3 * from_speeds,
        "second differences {mean} vs speed differences {from_speeds}"
    );
    let first = {
        let k = 1;
        (2..nd)
            .map(|j| ((s.states[k][nd + j] - s.states[k - 1][nd + j]) / h).powi(2))
            .sum::<f64>()
    };
    let goal = (first + from_speeds) / ((nd - 2) as f64 * n as f64);
    let reported = a.goal_values[1].value;
    assert!(
        (goal - reported).abs() < 1e-9 * reported,
        "{goal} vs reported {reported}"
    );
}

/// The impact goal's hinge (`IMPACT_THRESHOLD_BW`, band `IMPACT_BAND_BW`): zero at and below
/// the threshold, `e/2` at the end of the band, the excess minus `e/2` beyond, and twice
/// continuously differentiable at both knots (value, slope and curvature from each side).
#[test]
fn impact_hinge_is_zero_below_the_threshold_and_twice_smooth() {
    use gaitpred::goals::{impact_penalty, IMPACT_BAND_BW as E, IMPACT_THRESHOLD_BW as T};
    assert_eq!(impact_penalty(T - 0.3, E), 0.0);
    assert_eq!(impact_penalty(T, E), 0.0);
    assert!((impact_penalty(T + E, E) - E / 2.0).abs() < 1e-15);
    assert!((impact_penalty(T + 1.0, E) - (1.0 - E / 2.0)).abs() < 1e-12);
    let h = |z: f64| {
        let d = impact_penalty(HyperDual64::from(z).derivative1().derivative2(), E);
        [d.re, d.eps1, d.eps1eps2]
    };
    for knot in [T, T + E] {
        let (lo, hi) = (h(knot - 1e-9), h(knot + 1e-9));
        assert!(
            (lo[0] - hi[0]).abs() < 1e-8,
            "value at {knot}: {lo:?} {hi:?}"
        );
        assert!(
            (lo[1] - hi[1]).abs() < 1e-6,
            "slope at {knot}: {lo:?} {hi:?}"
        );
        assert!(
            (lo[2] - hi[2]).abs() < 1e-5,
            "curvature at {knot}: {lo:?} {hi:?}"
        );
    }
    // slope 1 and no curvature beyond the band, a positive curvature inside it
    assert_eq!(h(T + 0.5)[1..], [1.0, 0.0]);
    assert!(h(T + E / 2.0)[2] > 0.0);
}

/// The impact goal on gait states pushed into the ground: the load is the feet's summed
/// vertical ground reaction force over the body weight (`GaitModel::foot_forces`), zero with the
/// body lifted off the ground, and its exact first and second derivatives (through the sole's
/// 20 contact points and the skeleton's kinematics) agree with central differences, inside
/// the hinge's band and beyond it.
#[test]
fn impact_goal_derivatives_match_finite_differences_on_loaded_states() {
    use collocation::RunningCost;
    use gaitpred::goals::{ImpactGoal, IMPACT_BAND_BW, IMPACT_THRESHOLD_BW};
    let model = paper_model(9.81).unwrap();
    let goal = ImpactGoal::new(&model);
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let guess = builtin_guess(&model, &opts).unwrap();
    let l = model.layout().clone();
    let n = l.n_dof;
    let y = l.vertical().unwrap();
    let no_u = vec![0.0; l.n_muscles()];
    let cost = |x: &[f64]| goal.eval(x, &no_u, &[]);
    // double support near the start of the guess's cycle
    let base = guess.states[1].clone();
    let load = |x: &[f64]| model.vertical_grf_bw(&x[..n], &x[n..2 * n]);
    let mut lifted = base.clone();
    lifted[y] += 0.5;
    assert!(load(&lifted) < 1e-3, "lifted load {}", load(&lifted));
    assert_eq!(cost(&lifted), 0.0);
    // the load by its own route: the sum of the 20 contact points' vertical forces
    let legs = model.foot_forces(&base[..n], &base[n..2 * n]);
    let by_hand: f64 = legs
        .iter()
        .flat_map(|f| f.points.iter().map(|(_, force)| force[1]))
        .sum::<f64>()
        / model.body_weight_n();
    assert!(by_hand > 0.05, "load of the guess's node 1: {by_hand}");
    assert!(
        (load(&base) - by_hand).abs() < 1e-12,
        "{} vs {by_hand}",
        load(&base)
    );
    for target in [IMPACT_THRESHOLD_BW + 0.5 * IMPACT_BAND_BW, 2.3] {
        // lower the body (bisection on the root height) until the load is `target`
        let (mut lo, mut hi) = (-0.2, 0.5);
        let mut x = base.clone();
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            x[y] = base[y] + mid;
            if load(&x) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((load(&x) - target).abs() < 1e-6, "load {}", load(&x));
        // a velocity so that damping and friction take part
        for j in 0..n {
            x[n + j] += 0.05 * (j as f64 - 4.0);
        }
        let f0 = cost(&x);
        assert!(f0 > 0.0, "penalty at load {target}: {f0}");
        for j in 0..2 * n {
            let xd = seed_dual(&x, j);
            let ud: Vec<Dual64> = no_u.iter().map(|&v| Dual64::from(v)).collect();
            let exact = goal.eval(&xd, &ud, &[]).eps;
            let hs = 1e-7;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += hs;
            xm[j] -= hs;
            let fd = (cost(&xp) - cost(&xm)) / (2.0 * hs);
            assert!(
                (exact - fd).abs() < 1e-5 * (1.0 + exact.abs()),
                "load {target}, input {j}: {exact} vs {fd}"
            );
            let xh = seed_hyper(&x, j);
            let uh: Vec<HyperDual64> = no_u.iter().map(|&v| HyperDual64::from(v)).collect();
            let second = goal.eval(&xh, &uh, &[]).eps1eps2;
            let h2 = 1e-5;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h2;
            xm[j] -= h2;
            let fd2 = (cost(&xp) - 2.0 * f0 + cost(&xm)) / (h2 * h2);
            assert!(
                (second - fd2).abs() < 2e-3 * (1.0 + second.abs()),
                "load {target}, input {j}: second {second} vs {fd2}"
            );
        }
    }
}
