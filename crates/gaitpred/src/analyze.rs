//! What did the muscles do in a given motion: inverse dynamics of the skeleton on measured (or
//! simulated) kinematics and ground reaction forces, then static optimisation of the muscle
//! activations frame by frame, each frame a convex QP solved by clarabel. See docs/analysis.md.
//!
//! * **Input** ([`read_measured`]): an OpenSim motion file (`.mot`/`.sto`: every coordinate of
//!   the skeleton by name, angles in degrees if `inDegrees=yes`) and optionally ground loads in
//!   the layout of `grf.mot` (per foot `ground_force_<s>_v{x,y}` (N), `ground_force_<s>_px`
//!   (m, on the ground line), `ground_torque_<s>_z` (N m)), as every gaitpred result writes them.
//! * **Inverse dynamics** ([`inverse_dynamics`]): speeds and accelerations by central differences
//!   of the coordinates (second order on any spacing, one-sided at the ends), then the residual
//!   of the equations of motion (paper Eq. 22) with the ground loads as applied forces:
//!   `Q = D q'' + C q' + G - Q_passive - Q_ground` is what the muscles must supply. At the joint
//!   coordinates it is the muscle moment; plus the passive moment it is the net joint moment
//!   (OpenSim's inverse dynamics); at the root coordinates, where the model has no actuator, it
//!   is the residual force and moment (zero for a consistent motion).
//! * **Static optimisation** ([`static_optimisation`]): per frame, activations `a` in `[0, 1]`
//!   and reserve moments `r` minimise `sum_i w_i a_i^2 + c sum_j r_j^2` (Eq. 35's volume weights
//!   `w_i`, exponent 2) subject to `sum_i R_ji F_i(a_i) + r_j = Q_j` at every joint `j`, with
//!   rigid tendons: the fibre at `L_ce = L_mt - L_slack`, `L_ce' = L_mt'`, so that the muscle's
//!   own force law gives `F_i(a) = F_p,i + a F_a,i` (its contraction residual with the tendon at
//!   slack; `F_a = F(1) - F(0)`, `F_p = F(0)`).

use crate::opensim::read_storage;
use crate::Error;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use contact::ContactModel;
use gait::model::GaitModel;
use lowlimb_dyn::Skeleton;
use musculo_core::{Muscle, MusclePath};
use serde::Serialize;
use std::path::Path;

/// The ground load on one foot: force (N, ground on foot), its point on the ground line (world
/// x, m) and the free torque about z (N m).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct FootLoad {
    /// `[f_x, f_y]` (N).
    pub force: [f64; 2],
    /// Point of application on the ground line, world x (m).
    pub point_x: f64,
    /// Free torque about z (N m, counter-clockwise +).
    pub torque: f64,
}

/// A motion to analyse: times, all coordinates per frame (rad, m), ground loads per frame and
/// leg (none: no ground contact).
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// Frame times (s), increasing.
    pub times: Vec<f64>,
    /// Coordinates per frame, in the skeleton's order (rad; root translations m).
    pub q: Vec<Vec<f64>>,
    /// Ground loads per frame, one per leg (right, left).
    pub loads: Vec<Vec<FootLoad>>,
}

/// Reads a motion (and optionally ground loads) for `model`; errors name the file, row and
/// column. The loads are interpolated linearly onto the motion's times.
pub fn read_measured<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    motion: &Path,
    grf: Option<&Path>,
) -> Result<Measured, Error> {
    let m = read_storage(motion)?;
    let l = model.layout();
    let coords = model.skeleton_coordinate_names();
    let mut cols = Vec::new();
    for c in &coords {
        cols.push(
            m.column(c)
                .ok_or_else(|| Error::data(motion, None, Some(c), "missing column"))?,
        );
    }
    if m.times.len() < 3 {
        return Err(Error::data(motion, None, None, "fewer than 3 rows"));
    }
    m.check_increasing_times(motion)?;
    let q: Vec<Vec<f64>> = (0..m.times.len())
        .map(|k| {
            (0..coords.len())
                .map(|j| {
                    let v = cols[j][k];
                    if m.in_degrees && !l.root_translations.contains(&j) {
                        v.to_radians()
                    } else {
                        v
                    }
                })
                .collect()
        })
        .collect();
    let loads = match grf {
        None => vec![vec![FootLoad::default(); l.legs.len()]; m.times.len()],
        Some(p) => {
            let g = read_storage(p)?;
            let mut per_leg = Vec::new();
            for leg in &l.legs {
                let s = &leg.side;
                let get = |name: String| {
                    g.column(&name)
                        .ok_or_else(|| Error::data(p, None, Some(&name), "missing column"))
                };
                per_leg.push([
                    get(format!("ground_force_{s}_vx"))?,
                    get(format!("ground_force_{s}_vy"))?,
                    get(format!("ground_force_{s}_px"))?,
                    get(format!("ground_torque_{s}_z"))?,
                ]);
            }
            m.times
                .iter()
                .map(|&t| {
                    per_leg
                        .iter()
                        .map(|c| {
                            let at = |y: &Vec<f64>| crate::results::interp(&g.times, y, t);
                            FootLoad {
                                force: [at(&c[0]), at(&c[1])],
                                point_x: at(&c[2]),
                                torque: at(&c[3]),
                            }
                        })
                        .collect()
                })
                .collect()
        }
    };
    Ok(Measured {
        times: m.times.clone(),
        q,
        loads,
    })
}

/// First and second derivatives of `y(t)` at sample `k` by the three-point formulas on any
/// spacing (one-sided at the ends).
fn derivatives(t: &[f64], y: &[f64], k: usize) -> (f64, f64) {
    let n = t.len();
    let (a, b, c) = if k == 0 {
        (0, 1, 2)
    } else if k == n - 1 {
        (n - 3, n - 2, n - 1)
    } else {
        (k - 1, k, k + 1)
    };
    let (h1, h2) = (t[b] - t[a], t[c] - t[b]);
    let (d1, d2) = ((y[b] - y[a]) / h1, (y[c] - y[b]) / h2);
    let second = 2.0 * (d2 - d1) / (h1 + h2);
    // the first derivative of the parabola through the three points, at t[k]
    let first = d1 + second * (t[k] - t[a] - 0.5 * h1);
    (first, second)
}

/// The result of [`inverse_dynamics`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InverseDynamics {
    /// Frame times (s).
    pub times: Vec<f64>,
    /// Speeds per frame (rad/s, m/s), by central differences.
    pub qd: Vec<Vec<f64>>,
    /// What the muscles must supply per frame and coordinate, `D q'' + C q' + G - Q_passive -
    /// Q_ground` (N m at the joints; at the root coordinates the residual, N or N m).
    pub muscle_generalised_force: Vec<Vec<f64>>,
    /// Net joint moment per frame and coordinate (muscle plus passive), as OpenSim's inverse
    /// dynamics reports it.
    pub net_generalised_force: Vec<Vec<f64>>,
}

/// Inverse dynamics of `m` on `model`'s skeleton (see the module documentation).
pub fn inverse_dynamics<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    m: &Measured,
) -> InverseDynamics {
    let sk = &model.skeleton;
    let l = model.layout();
    let n = l.n_dof;
    let frames = m.times.len();
    let cols: Vec<Vec<f64>> = (0..n).map(|j| m.q.iter().map(|q| q[j]).collect()).collect();
    let mut out = InverseDynamics {
        times: m.times.clone(),
        qd: Vec::with_capacity(frames),
        muscle_generalised_force: Vec::with_capacity(frames),
        net_generalised_force: Vec::with_capacity(frames),
    };
    for k in 0..frames {
        let (qd, qdd): (Vec<f64>, Vec<f64>) =
            (0..n).map(|j| derivatives(&m.times, &cols[j], k)).unzip();
        let q = &m.q[k];
        let st = sk.body_states(q, &qd);
        // Q_ground = J_p^T F + (d angle / dq) T for each foot's load (Eq. 22, E'(q) F_ext)
        let mut applied = vec![0.0; n];
        for (leg, load) in l.legs.iter().zip(&m.loads[k]) {
            let b = leg.contact_bodies[0];
            let (s, c) = st[b].angle.sin_cos();
            let d = [
                load.point_x - st[b].origin.position[0],
                -st[b].origin.position[1],
            ];
            let local = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
            let p = st[b].point(local);
            for (i, a) in applied.iter_mut().enumerate() {
                *a += p.jacobian[0][i] * load.force[0]
                    + p.jacobian[1][i] * load.force[1]
                    + st[b].angle_jacobian[i] * load.torque;
            }
        }
        let mut res = vec![0.0; n];
        sk.dynamics_residual_with_states(&st, q, &qd, &qdd, &applied, &mut res);
        let mut passive = vec![0.0; n];
        sk.add_passive_forces(q, &qd, &mut passive);
        out.net_generalised_force
            .push(res.iter().zip(&passive).map(|(a, b)| a + b).collect());
        out.muscle_generalised_force.push(res);
        out.qd.push(qd);
    }
    out
}

/// Settings of [`static_optimisation`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StaticOptimisationSettings {
    /// Cost of a reserve moment, per (N m)^2. Default 1: a 1 N m reserve costs about as much
    /// as the largest muscle fully active, so reserves are used only where the muscles cannot
    /// produce the moment.
    pub reserve_weight: f64,
}

impl StaticOptimisationSettings {
    /// Checks the settings; errors name the setting and value.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.reserve_weight.is_finite() && self.reserve_weight > 0.0) {
            return Err(Error::invalid(
                "reserve-weight",
                self.reserve_weight,
                "must be positive",
            ));
        }
        Ok(())
    }
}

impl Default for StaticOptimisationSettings {
    fn default() -> Self {
        Self {
            reserve_weight: 1.0,
        }
    }
}

/// One frame's QP data: moment arms `arms[j][i]` (m) of muscle `i` about joint `j`, active and
/// passive force coefficients `F_i(a) = passive_i + a active_i` (N), Eq. 35 weights, the joint
/// moments to produce (N m).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameProblem {
    /// Moment arms, joint by muscle (m).
    pub arms: Vec<Vec<f64>>,
    /// Active force per unit activation (N).
    pub active: Vec<f64>,
    /// Force at zero activation (N).
    pub passive: Vec<f64>,
    /// Eq. 35 weights.
    pub weights: Vec<f64>,
    /// Moments to produce per joint (N m).
    pub moments: Vec<f64>,
}

/// One frame's solution, with clarabel's multipliers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameSolution {
    /// Activations.
    pub activations: Vec<f64>,
    /// Reserve moments per joint (N m).
    pub reserves: Vec<f64>,
    /// clarabel's status (`Solved`, ...).
    pub status: String,
    /// Whether it is `Solved`.
    pub solved: bool,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Multipliers of the moment equalities, then of `-a <= 0`, then of `a <= 1`.
    pub duals: Vec<f64>,
}

/// Solves one frame's QP with clarabel (variables `[a; r]`; `P = 2 diag(w, c)`; the moment
/// equalities as a zero cone, the activation bounds as a nonnegative cone).
pub fn solve_frame(p: &FrameProblem, reserve_weight: f64) -> Result<FrameSolution, Error> {
    let (nj, nm) = (p.moments.len(), p.active.len());
    let nv = nm + nj;
    // P: diagonal, upper triangle in CSC
    let mut pdiag: Vec<f64> = p.weights.iter().map(|w| 2.0 * w).collect();
    pdiag.extend(std::iter::repeat_n(2.0 * reserve_weight, nj));
    let pm = CscMatrix::new(nv, nv, (0..=nv).collect(), (0..nv).collect(), pdiag);
    let q = vec![0.0; nv];
    // A x + s = b: rows 0..nj equalities sum_i R_ji active_i a_i + r_j = Q_j - sum R passive;
    // rows nj..nj+nm: -a_i + s = 0 (s >= 0); rows nj+nm..: a_i + s = 1.
    let rows = nj + 2 * nm;
    let mut colptr = vec![0usize];
    let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
    for i in 0..nm {
        for j in 0..nj {
            let v = p.arms[j][i] * p.active[i];
            if v != 0.0 {
                rowval.push(j);
                nzval.push(v);
            }
        }
        rowval.push(nj + i);
        nzval.push(-1.0);
        rowval.push(nj + nm + i);
        nzval.push(1.0);
        colptr.push(rowval.len());
    }
    for j in 0..nj {
        rowval.push(j);
        nzval.push(1.0);
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(rows, nv, colptr, rowval, nzval);
    let mut b: Vec<f64> = (0..nj)
        .map(|j| p.moments[j] - (0..nm).map(|i| p.arms[j][i] * p.passive[i]).sum::<f64>())
        .collect();
    b.extend(std::iter::repeat_n(0.0, nm));
    b.extend(std::iter::repeat_n(1.0, nm));
    let cones = [
        SupportedConeT::ZeroConeT(nj),
        SupportedConeT::NonnegativeConeT(2 * nm),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_threads(1)
        .build()
        .map_err(|e| Error::Model(format!("clarabel settings: {e:?}")))?;
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings)
        .map_err(|e| Error::Model(format!("clarabel: {e:?}")))?;
    solver.solve();
    let s = &solver.solution;
    Ok(FrameSolution {
        activations: s.x[..nm].to_vec(),
        reserves: s.x[nm..].to_vec(),
        status: format!("{:?}", s.status),
        solved: s.status == SolverStatus::Solved,
        iterations: s.iterations,
        duals: s.z.clone(),
    })
}

/// The result of [`static_optimisation`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StaticOptimisation {
    /// Activations per frame and muscle.
    pub activations: Vec<Vec<f64>>,
    /// Muscle forces per frame (N), `F_p + a F_a`.
    pub forces: Vec<Vec<f64>>,
    /// Reserve moments per frame and joint (N m), joints leg by leg: hip, knee, ankle.
    pub reserves: Vec<Vec<f64>>,
    /// Frames whose QP clarabel did not report `Solved`.
    pub unsolved_frames: Vec<usize>,
    /// The settings used.
    pub settings: StaticOptimisationSettings,
}

/// Static optimisation on the joint moments of `id` (see the module documentation). Errors
/// for bad settings or a QP clarabel cannot set up.
pub fn static_optimisation<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    m: &Measured,
    id: &InverseDynamics,
    settings: &StaticOptimisationSettings,
) -> Result<StaticOptimisation, Error> {
    settings.validate()?;
    let l = model.layout();
    let nm = l.n_muscles();
    let joints: Vec<usize> = l
        .legs
        .iter()
        .flat_map(|leg| [leg.hip, leg.knee, leg.ankle])
        .collect();
    let weights: Vec<f64> = (0..nm)
        .map(|i| model.muscle(i).muscle.volume_weight())
        .collect();
    let mut out = StaticOptimisation {
        activations: Vec::new(),
        forces: Vec::new(),
        reserves: Vec::new(),
        unsolved_frames: Vec::new(),
        settings: *settings,
    };
    for k in 0..m.times.len() {
        let (q, qd) = (&m.q[k], &id.qd[k]);
        let lmt = model.muscle_lengths(q);
        let mut arms = vec![vec![0.0; nm]; joints.len()];
        let (mut active, mut passive) = (vec![0.0; nm], vec![0.0; nm]);
        for i in 0..nm {
            let pm = model.muscle(i);
            let js = l.angles_of(i);
            let mut r = [0.0; 3];
            pm.path.moment_arms(&js.map(|j| q[j]), &mut r);
            let lmt_dot: f64 = -(0..3).map(|b| r[b] * qd[js[b]]).sum::<f64>();
            for (b, &j) in js.iter().enumerate() {
                let row = joints.iter().position(|&x| x == j).expect("a joint");
                arms[row][i] = r[b];
            }
            // rigid tendon: the tendon at slack, the fibre takes the rest
            let mu = &pm.muscle;
            let lopt = mu.optimal_fiber_length_m();
            let lce = (lmt[i] - mu.tendon_slack_length_m()) / lopt;
            let lce_dot = lmt_dot / lopt;
            let force = |a: f64| -mu.contraction_residual(lce, lce_dot, lmt[i], a);
            let (f0, f1) = (force(0.0), force(1.0));
            passive[i] = f0 * mu.max_isometric_force_n();
            active[i] = (f1 - f0) * mu.max_isometric_force_n();
        }
        let p = FrameProblem {
            arms,
            active: active.clone(),
            passive: passive.clone(),
            weights: weights.clone(),
            moments: joints
                .iter()
                .map(|&j| id.muscle_generalised_force[k][j])
                .collect(),
        };
        let s = solve_frame(&p, settings.reserve_weight)?;
        if !s.solved {
            out.unsolved_frames.push(k);
        }
        out.forces.push(
            (0..nm)
                .map(|i| passive[i] + s.activations[i] * active[i])
                .collect(),
        );
        out.activations.push(s.activations);
        out.reserves.push(s.reserves);
    }
    Ok(out)
}

/// `summary.json` of an analysis.
#[derive(Clone, Debug, Serialize)]
pub struct AnalysisSummary {
    /// The motion file analysed.
    pub motion: String,
    /// The ground loads (`null`: none).
    pub grf: Option<String>,
    /// The joint angles the motion was reconstructed from by tracking (`gaitpred analyze` of
    /// angles only; `null`: the motion was given).
    pub reconstructed_from: Option<String>,
    /// Gravity of the model (m/s^2).
    pub gravity_m_s2: f64,
    /// Frames.
    pub frames: usize,
    /// RMS over the frames of the residual at each root coordinate (N or N m): zero for a
    /// motion consistent with the ground loads; OpenSim calls these residual forces.
    pub root_residual_rms: std::collections::BTreeMap<String, f64>,
    /// RMS of the reserve moment per joint (N m).
    pub reserve_rms_nm: std::collections::BTreeMap<String, f64>,
    /// Largest reserve moment magnitude (N m).
    pub reserve_max_nm: f64,
    /// Frames whose QP did not report `Solved`.
    pub unsolved_frames: Vec<usize>,
    /// Heel strikes of the right leg found in the ground loads (s; see [`heel_strikes`]).
    pub heel_strikes_r_s: Vec<f64>,
    /// Timing of the right leg's activations against the EMG-on periods of normal walking
    /// (Perry 1992), averaged over the complete right cycles (empty without one).
    pub emg_timing: std::collections::BTreeMap<String, crate::results::EmgTiming>,
    /// The static optimisation's settings.
    pub settings: StaticOptimisationSettings,
    /// Wall-clock time (s).
    pub wall_time_s: f64,
}

/// The joint names `<coordinate>` of the legs' hip, knee, ankle, leg by leg (the order of
/// [`StaticOptimisation::reserves`]).
fn joint_names<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
) -> Vec<String> {
    let names = model.skeleton_coordinate_names();
    model
        .layout()
        .legs
        .iter()
        .flat_map(|leg| [leg.hip, leg.knee, leg.ankle])
        .map(|j| names[j].clone())
        .collect()
}

/// The coordinates without an actuator, whose inverse-dynamics force is a residual: the root
/// translations and the trunk angle.
fn root_coordinates(l: &gait::model::Layout) -> Vec<usize> {
    l.root_translations
        .iter()
        .copied()
        .chain(l.trunk())
        .collect()
}

/// The summary of an analysis (the caller sets `motion`, `grf` and `wall_time_s`).
pub fn summarise<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    m: &Measured,
    id: &InverseDynamics,
    so: &StaticOptimisation,
) -> AnalysisSummary {
    let l = model.layout();
    let names = model.skeleton_coordinate_names();
    let rms = |col: &dyn Fn(usize) -> f64, n: usize| {
        ((0..n).map(|k| col(k).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt()
    };
    let frames = id.times.len();
    let mut root = std::collections::BTreeMap::new();
    let roots = root_coordinates(l);
    for c in roots {
        root.insert(
            names[c].clone(),
            rms(&|k| id.muscle_generalised_force[k][c], frames),
        );
    }
    let strikes = right_heel_strikes(model, m);
    let mut reserve = std::collections::BTreeMap::new();
    for (j, name) in joint_names(model).into_iter().enumerate() {
        reserve.insert(name, rms(&|k| so.reserves[k][j], frames));
    }
    AnalysisSummary {
        motion: String::new(),
        grf: None,
        reconstructed_from: None,
        gravity_m_s2: model.skeleton.gravity_m_s2(),
        frames,
        root_residual_rms: root,
        reserve_rms_nm: reserve,
        reserve_max_nm: so
            .reserves
            .iter()
            .flatten()
            .fold(0.0f64, |m, r| m.max(r.abs())),
        unsolved_frames: so.unsolved_frames.clone(),
        emg_timing: emg_timing(model, &id.times, so, &strikes),
        heel_strikes_r_s: strikes,
        settings: so.settings,
        wall_time_s: 0.0,
    }
}

/// Times (s) at which leg `leg`'s vertical ground force rises through
/// [`crate::results::CONTACT_THRESHOLD_BW`] body weights (`body_weight_n`), linearly
/// interpolated between frames: the heel strikes of that leg.
pub fn heel_strikes(m: &Measured, leg: usize, body_weight_n: f64) -> Vec<f64> {
    let thr = crate::results::CONTACT_THRESHOLD_BW * body_weight_n;
    let fy = |k: usize| m.loads[k].get(leg).map_or(0.0, |l| l.force[1]);
    let mut out = Vec::new();
    for k in 1..m.times.len() {
        let (a, b) = (fy(k - 1), fy(k));
        if a < thr && b >= thr {
            let s = (thr - a) / (b - a);
            out.push(m.times[k - 1] + s * (m.times[k] - m.times[k - 1]));
        }
    }
    out
}

/// The right leg's heel strikes of `m` ([`heel_strikes`]); for a periodic motion (first and
/// last frame equal in every coordinate but the forward one and in the ground loads, as every
/// prediction's and tracking solution's `motion.mot` is: 0 % to 100 % of one cycle), a strike
/// found in the last interval also counts, one period earlier, at the first frame, so the one
/// cycle is complete.
pub fn right_heel_strikes<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    m: &Measured,
) -> Vec<f64> {
    let bw = model.body_weight_n();
    let mut s = heel_strikes(m, 0, bw);
    let n = m.times.len();
    let forward = model.layout().forward();
    let same_q = (0..m.q[0].len())
        .filter(|&j| Some(j) != forward)
        .all(|j| (m.q[0][j] - m.q[n - 1][j]).abs() < 1e-6);
    let same_loads = m.loads[0]
        .iter()
        .zip(&m.loads[n - 1])
        .all(|(a, b)| (0..2).all(|i| (a.force[i] - b.force[i]).abs() < 1e-6 * bw));
    if same_q && same_loads && n >= 3 {
        let (t0, period) = (m.times[0], m.times[n - 1] - m.times[0]);
        if let Some(&last) = s.last() {
            if last > m.times[n - 2] && s.first().is_none_or(|&f| f - period < t0 + 1e-12) {
                s.insert(0, (last - period).max(t0));
            }
        }
    }
    s
}

/// Percent of the gait cycle of each time, from consecutive heel strikes (0 % at a strike);
/// `None` outside complete cycles.
pub fn cycle_percent(times: &[f64], strikes: &[f64]) -> Vec<Option<f64>> {
    times
        .iter()
        .map(|&t| {
            strikes
                .windows(2)
                .find(|w| t >= w[0] && t <= w[1])
                .map(|w| 100.0 * (t - w[0]) / (w[1] - w[0]))
        })
        .collect()
}

/// Timing of the right leg's static-optimisation activations against the EMG-on periods of
/// normal walking ([`crate::results::emg_on_periods`]), averaged over the complete right gait
/// cycles between `strikes` (none: empty).
pub fn emg_timing<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    times: &[f64],
    so: &StaticOptimisation,
    strikes: &[f64],
) -> std::collections::BTreeMap<String, crate::results::EmgTiming> {
    let periods = crate::results::emg_on_periods();
    let mut out = std::collections::BTreeMap::new();
    let names = crate::results::muscle_short_names(model);
    for (i, name) in names.iter().enumerate() {
        let Some(p) = periods.get(name) else {
            continue;
        };
        let per_cycle: Vec<crate::results::EmgTiming> = strikes
            .windows(2)
            .filter_map(|w| {
                let (pct, a): (Vec<f64>, Vec<f64>) = times
                    .iter()
                    .zip(&so.activations)
                    .filter(|(t, _)| **t >= w[0] && **t <= w[1])
                    .map(|(t, a)| (100.0 * (t - w[0]) / (w[1] - w[0]), a[i]))
                    .unzip();
                (pct.len() >= 3).then(|| crate::results::emg_timing_of(&pct, &a, p))
            })
            .collect();
        if !per_cycle.is_empty() {
            let n = per_cycle.len() as f64;
            let mean =
                |f: fn(&crate::results::EmgTiming) -> f64| per_cycle.iter().map(f).sum::<f64>() / n;
            out.insert(
                name.clone(),
                crate::results::EmgTiming {
                    activation_share_in_periods: mean(|e| e.activation_share_in_periods),
                    periods_share_of_cycle: mean(|e| e.periods_share_of_cycle),
                },
            );
        }
    }
    out
}

/// The `analysis.csv` text, in the column names of `trajectory.csv` (docs/outputs.md) for
/// what both have: `time_s`; `cycle_percent` (right leg, from its heel strikes; empty outside
/// complete cycles); the coordinates and speeds (`<coordinate>_rad`/`_m`,
/// `<coordinate>_speed_rad_s`/`_m_s`); per side the joint angles `<joint>_<s>_deg`, ground
/// forces `grf_vertical_<s>_bw`, `grf_fore_aft_<s>_bw`, `grf_vertical_<s>_n`,
/// `grf_fore_aft_<s>_n`, the static optimisation's `activation_<muscle>_<s>_frac` and
/// `force_<muscle>_<s>_n`, and per joint `muscle_moment_<joint>_<s>_nm` (what the muscles must
/// supply), `passive_moment_<joint>_<s>_nm`, `joint_moment_<joint>_<s>_nm` (net, OpenSim's
/// inverse dynamics), `reserve_moment_<joint>_<s>_nm`; then the root residuals
/// `residual_<coordinate>_n` / `_nm`.
pub fn analysis_csv<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    m: &Measured,
    id: &InverseDynamics,
    so: &StaticOptimisation,
) -> String {
    use crate::results::Joint;
    let l = model.layout();
    let coords = model.skeleton_coordinate_names();
    let mpl = l.muscles_per_leg;
    let names = crate::results::muscle_short_names(model);
    let bw = model.body_weight_n();
    let pct = cycle_percent(&id.times, &right_heel_strikes(model, m));
    let mut head = crate::results::motion_columns(model);
    let sides: Vec<&str> = l.legs.iter().map(|leg| leg.side.as_str()).collect();
    for s in &sides {
        for n in &names {
            head.push(format!("activation_{n}_{s}_frac"));
            head.push(format!("force_{n}_{s}_n"));
        }
    }
    for s in &sides {
        for what in [
            "muscle_moment",
            "passive_moment",
            "joint_moment",
            "reserve_moment",
        ] {
            head.extend(Joint::ALL.map(|j| format!("{what}_{}_{s}_nm", j.name())));
        }
    }
    let roots = root_coordinates(l);
    for &c in &roots {
        let unit = if l.root_translations.contains(&c) {
            "n"
        } else {
            "nm"
        };
        head.push(format!("residual_{}_{unit}", coords[c]));
    }
    let mut out = head.join(",");
    out.push('\n');
    let f = |v: f64| format!("{v:.9e}");
    for (k, pct) in pct.iter().enumerate() {
        let mut cells = vec![f(id.times[k]), pct.map(f).unwrap_or_default()];
        cells.extend(m.q[k].iter().map(|&v| f(v)));
        cells.extend(id.qd[k].iter().map(|&v| f(v)));
        for leg in &l.legs {
            cells.extend(Joint::ALL.map(|j| f(m.q[k][j.coordinate(leg)].to_degrees())));
        }
        for load in &m.loads[k] {
            let [fx, fy] = load.force;
            cells.extend([f(fy / bw), f(fx / bw), f(fy), f(fx)]);
        }
        for side in 0..sides.len() {
            for i in side * mpl..(side + 1) * mpl {
                cells.push(f(so.activations[k][i]));
                cells.push(f(so.forces[k][i]));
            }
        }
        for (side, leg) in l.legs.iter().enumerate() {
            let muscle = Joint::ALL.map(|j| id.muscle_generalised_force[k][j.coordinate(leg)]);
            let net = Joint::ALL.map(|j| id.net_generalised_force[k][j.coordinate(leg)]);
            cells.extend(muscle.map(f));
            cells.extend((0..3).map(|j| f(net[j] - muscle[j])));
            cells.extend(net.map(f));
            cells.extend((0..3).map(|j| f(so.reserves[k][3 * side + j])));
        }
        cells.extend(roots.iter().map(|&c| f(id.muscle_generalised_force[k][c])));
        out += &cells.join(",");
        out.push('\n');
    }
    out
}
