//! Objectives as goals: each term of a prediction's objective is a [`Goal`] (in the spirit of
//! OpenSim Moco's `MocoGoal`): a running cost with a weight, averaged over the cycle's duration
//! or divided by the distance walked ([`Per`]). The paper's objective is the single goal
//! [`GoalKind::Effort`] (Eq. 35); `gaitpred predict --objective` combines the built-in goals,
//! and code can add its own [`Goal`] to a [`PredictionOcp`] (see docs/objectives.md).
//!
//! Built-in goals (integrands per node; the transcription's time-averaged quadrature makes each
//! a mean over the cycle):
//! * `effort`: Eq. 35, volume-weighted activations to the power `exponent` (default 2);
//! * `metabolic`: the muscles' metabolic energy rate (Bhargava et al. 2004 with OpenSim's
//!   floors, [`musculo_core::metabolics`]) over the body mass (W/kg); per distance it is the
//!   muscles' cost of transport (J/(kg m));
//! * `metabolic_activation`: the same rate with the fibres recruited by the activation instead
//!   of the excitation ([`Recruitment`]; as the Falisse et al. 2019 code evaluates it);
//! * `passive`: mean over the six joints of the squared passive joint moment over the body
//!   mass ((N m/kg)^2);
//! * `activation_rate`: mean over the muscles of the squared activation rate `da/dt` (1/s^2);
//! * `acceleration`: mean over the skeleton's rotational coordinates (all but its root
//!   translations) of the squared angular acceleration ((rad/s^2)^2), the acceleration being
//!   the state derivative the backward-Euler defect imposes (a running cost of the state rates,
//!   [`collocation::RunningCost::rate_dependencies`]);
//! * `impact`: the feet's summed vertical ground reaction force above [`IMPACT_THRESHOLD_BW`] body
//!   weights, a smoothed hinge (body weights; SCONE's `ReactionForceMeasure`, Veerkamp et al.
//!   2021's foot-ground impact criterion).

use crate::predict::PredictionOcp;
use crate::Error;
use collocation::RunningCost;
use contact::ContactModel;
use gait::model::GaitModel;
use lowlimb_dyn::Skeleton;
use musculo_core::metabolics::{muscle_mass_kg, slow_twitch_fraction, Bhargava2004, EnergyInput};
use musculo_core::{Muscle, MusclePath};
use num_dual::DualNum;
use serde::Serialize;

/// What a goal's integral over the cycle is divided by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Per {
    /// The cycle duration: the goal is the mean of its integrand over time.
    #[default]
    Duration,
    /// The distance walked in the cycle (`v T`): the mean over time divided by the speed.
    Distance,
}

/// The built-in goals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "goal")]
pub enum GoalKind {
    /// Eq. 35 with its exponent.
    Effort {
        /// Exponent of the activations (2 in the paper).
        exponent: f64,
    },
    /// Metabolic energy rate of the muscles over the body mass (W/kg), fibres recruited by the
    /// excitation (Bhargava et al. 2004; OpenSim's probe).
    Metabolic,
    /// The same rate with the fibres recruited by the activation ([`Recruitment::Activation`]:
    /// as the Falisse et al. 2019 code and PredSim evaluate it).
    MetabolicActivation,
    /// Squared passive joint moments over the body mass ((N m/kg)^2).
    Passive,
    /// Squared activation rates (1/s^2).
    ActivationRate,
    /// Squared angular accelerations of the rotational coordinates ((rad/s^2)^2).
    Acceleration,
    /// Foot-ground impact: the feet's summed vertical ground reaction force above 1.5 body weights
    /// (body weights; [`ImpactGoal`]).
    Impact,
}

impl GoalKind {
    /// The goals without a parameter (all but `effort`), in the order the help lists them.
    pub const PLAIN: [GoalKind; 6] = [
        Self::Metabolic,
        Self::MetabolicActivation,
        Self::Passive,
        Self::ActivationRate,
        Self::Acceleration,
        Self::Impact,
    ];

    /// The name on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Effort { .. } => "effort",
            Self::Metabolic => "metabolic",
            Self::MetabolicActivation => "metabolic_activation",
            Self::Passive => "passive",
            Self::ActivationRate => "activation_rate",
            Self::Acceleration => "acceleration",
            Self::Impact => "impact",
        }
    }
}

/// One term of the objective: a goal, its weight and its normalisation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GoalSpec {
    /// The goal.
    pub kind: GoalKind,
    /// Its weight (non-negative).
    pub weight: f64,
    /// What its integral is divided by.
    pub per: Per,
}

impl GoalSpec {
    /// Parses a comma-separated list `name=weight[/duration|/distance]`, e.g.
    /// `effort=1,metabolic=0.01/distance`; `effort` may carry its exponent as
    /// `effort^3=1`. Names: `effort`, `metabolic`, `metabolic_activation`, `passive`,
    /// `activation_rate`,
    /// `acceleration`, `impact`. Errors name
    /// the term and what is wrong.
    pub fn parse_list(text: &str) -> Result<Vec<Self>, Error> {
        let bad = |term: &str, why: &str| Error::invalid("objective", term, why);
        let mut out: Vec<Self> = Vec::new();
        for term in text.split(',').map(str::trim) {
            if term.is_empty() {
                return Err(bad(text, "has an empty term"));
            }
            let (name, rest) = term
                .split_once('=')
                .ok_or_else(|| bad(term, "must be name=weight, e.g. metabolic=0.01/distance"))?;
            let (weight, per) = match rest.split_once('/') {
                None => (rest, Per::Duration),
                Some((w, "duration")) => (w, Per::Duration),
                Some((w, "distance")) => (w, Per::Distance),
                Some(_) => return Err(bad(term, "the divisor must be /duration or /distance")),
            };
            let weight: f64 = weight
                .trim()
                .parse()
                .map_err(|_| bad(term, "the weight is not a number"))?;
            let (name, exponent) = match name.trim().split_once('^') {
                None => (name.trim(), None),
                Some((n, e)) => (
                    n.trim(),
                    Some(
                        e.trim()
                            .parse::<f64>()
                            .map_err(|_| bad(term, "the exponent is not a number"))?,
                    ),
                ),
            };
            let kind = if name == "effort" {
                GoalKind::Effort {
                    exponent: exponent.unwrap_or(2.0),
                }
            } else if let Some(&k) = GoalKind::PLAIN.iter().find(|k| k.name() == name) {
                if exponent.is_some() {
                    return Err(bad(term, "only effort takes an exponent"));
                }
                k
            } else {
                let names: Vec<&str> = GoalKind::PLAIN.iter().map(GoalKind::name).collect();
                return Err(bad(
                    term,
                    &format!("unknown goal (effort, {})", names.join(", ")),
                ));
            };
            let spec = Self { kind, weight, per };
            spec.validate()?;
            if out.iter().any(|g| g.kind.name() == kind.name()) {
                return Err(bad(term, "names a goal twice"));
            }
            out.push(spec);
        }
        Ok(out)
    }

    /// Checks the weight and exponent.
    pub fn validate(&self) -> Result<(), Error> {
        let name = self.kind.name();
        if !(self.weight.is_finite() && self.weight >= 0.0) {
            return Err(Error::invalid(
                "objective",
                format!("{name}={}", self.weight),
                "weights must be finite and non-negative",
            ));
        }
        if let GoalKind::Effort { exponent } = self.kind {
            if !(exponent.is_finite() && exponent >= 1.0) {
                return Err(Error::invalid(
                    "objective",
                    format!("effort^{exponent}"),
                    "the exponent must be at least 1",
                ));
            }
        }
        Ok(())
    }

    /// The text form, as [`GoalSpec::parse_list`] reads it.
    pub fn to_text(&self) -> String {
        let name = match self.kind {
            GoalKind::Effort { exponent } if exponent != 2.0 => format!("effort^{exponent}"),
            k => k.name().to_string(),
        };
        let per = match self.per {
            Per::Duration => "",
            Per::Distance => "/distance",
        };
        format!("{name}={}{per}", self.weight)
    }
}

/// One term of a prediction's objective, for any gait model.
pub trait Goal<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>: Send + Sync {
    /// Name for reports.
    fn name(&self) -> String;
    /// The integrand at one node (state `x`, its derivative `xdot` as the transcription takes
    /// it, excitations `u`), in the goal's units.
    fn integrand(&self, x: &[f64], xdot: &[f64], u: &[f64]) -> f64;
    /// Adds the goal to `ocp` as a running cost with weight `weight` (the caller has folded in
    /// the normalisation and the objective scale).
    fn add_to<'a>(
        &self,
        ocp: PredictionOcp<'a, S, M, P, C>,
        weight: f64,
    ) -> PredictionOcp<'a, S, M, P, C>;
}

/// A goal's value on a solution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GoalValue {
    /// The term as given.
    pub spec: GoalSpec,
    /// Its value, normalised as its `per` says (without the weight).
    pub value: f64,
    /// `weight * value`.
    pub weighted: f64,
}

/// The built-in goal of `spec` on `model`; an error if the model cannot provide it (a muscle
/// without fibre force parts or fibre-type data for `metabolic`).
pub fn instantiate<S, M, P, C>(
    spec: &GoalSpec,
    model: &GaitModel<S, M, P, C>,
) -> Result<Box<dyn Goal<S, M, P, C>>, Error>
where
    S: Skeleton + Clone + 'static,
    M: Muscle + Clone + 'static,
    P: MusclePath + Clone + 'static,
    C: ContactModel + Clone + 'static,
{
    spec.validate()?;
    Ok(match spec.kind {
        GoalKind::Effort { exponent } => Box::new(Term {
            name: "effort",
            cost: crate::predict::Effort::new(model, exponent),
        }),
        GoalKind::Metabolic => Box::new(MetabolicGoal::new(model)?),
        GoalKind::MetabolicActivation => {
            Box::new(MetabolicGoal::new(model)?.with_recruitment(Recruitment::Activation))
        }
        GoalKind::Passive => Box::new(Term {
            name: "passive",
            cost: PassiveGoal {
                model: model.clone(),
            },
        }),
        GoalKind::ActivationRate => Box::new(Term {
            name: "activation_rate",
            cost: ActivationRateGoal {
                model: model.clone(),
            },
        }),
        GoalKind::Acceleration => Box::new(Term {
            name: "acceleration",
            cost: AccelerationGoal::new(model),
        }),
        GoalKind::Impact => Box::new(Term {
            name: "impact",
            cost: ImpactGoal::new(model),
        }),
    })
}

/// The values of `goals` on a solution's nodes `1..=N` over `duration_s` (the transcription's
/// quadrature; the state derivative at node `k` is `(x_k - x_{k-1}) N / duration_s`).
pub fn goal_values<S, M, P, C>(
    model: &GaitModel<S, M, P, C>,
    goals: &[GoalSpec],
    speed_m_s: f64,
    duration_s: f64,
    states: &[Vec<f64>],
    controls: &[Vec<f64>],
) -> Result<Vec<GoalValue>, Error>
where
    S: Skeleton + Clone + 'static,
    M: Muscle + Clone + 'static,
    P: MusclePath + Clone + 'static,
    C: ContactModel + Clone + 'static,
{
    let n = states.len() - 1;
    let rate = n as f64 / duration_s;
    let xdot = |k: usize| -> Vec<f64> {
        states[k]
            .iter()
            .zip(&states[k - 1])
            .map(|(a, b)| (a - b) * rate)
            .collect()
    };
    goals
        .iter()
        .map(|spec| {
            let g = instantiate(spec, model)?;
            let mean = (1..=n)
                .map(|k| g.integrand(&states[k], &xdot(k), &controls[k]))
                .sum::<f64>()
                / n as f64;
            let value = match spec.per {
                Per::Duration => mean,
                Per::Distance => mean / speed_m_s,
            };
            Ok(GoalValue {
                spec: *spec,
                value,
                weighted: spec.weight * value,
            })
        })
        .collect()
}

/// A goal that is one running cost: its name and the cost.
struct Term<T> {
    name: &'static str,
    cost: T,
}

impl<S, M, P, C, T> Goal<S, M, P, C> for Term<T>
where
    S: Skeleton + Clone + 'static,
    M: Muscle + Clone + 'static,
    P: MusclePath + Clone + 'static,
    C: ContactModel + Clone + 'static,
    T: RunningCost + Clone + Send + Sync + 'static,
{
    fn name(&self) -> String {
        self.name.into()
    }
    fn integrand(&self, x: &[f64], xdot: &[f64], u: &[f64]) -> f64 {
        self.cost.eval_with_rates(1, 1, x, xdot, u, &[])
    }
    fn add_to<'a>(
        &self,
        ocp: PredictionOcp<'a, S, M, P, C>,
        weight: f64,
    ) -> PredictionOcp<'a, S, M, P, C> {
        ocp.add_running_cost(weight, self.cost.clone())
    }
}

/// What recruits the fibres in the activation and maintenance heat rates of a
/// [`MetabolicGoal`] (the `u` of `u_ST = sin(pi u / 2)`, `u_FT = 1 - cos(pi u / 2)`,
/// Bhargava et al. 2004 Eq. 3-4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Recruitment {
    /// The excitation, as Bhargava et al. write it and OpenSim's
    /// `Bhargava2004MuscleMetabolicsProbe` evaluates it (goal `metabolic`).
    Excitation,
    /// The activation, as the Falisse et al. (2019) code evaluates the same model (3dpredictsim
    /// and PredSim call `getMetabolicEnergySmooth2004all` with the activations in both the
    /// excitation and the activation argument; their muscles have no separate excitation
    /// variable). Goal `metabolic_activation`. In this transcription the excitations are
    /// controls that no other term of the objective touches, and `sin(pi u / 2)` is concave:
    /// with the excitation recruiting, the cost's curvature in each node's excitation is
    /// negative wherever that excitation is high (at the optimal fibre length above 0.31 for the
    /// soleus, 0.47 for the tibialis anterior, 0.65-0.82 for the others; docs/objectives.md,
    /// "Which signal recruits the fibres"). With the activation, a
    /// state tied to its neighbours by the activation dynamics, the excitations enter the
    /// problem through those dynamics only.
    Activation,
}

/// The metabolic goal: `sum_i E_i(x, u) / m_body` over the muscles.
#[derive(Clone)]
pub struct MetabolicGoal<S, M, P, C> {
    model: GaitModel<S, M, P, C>,
    energy: Vec<Bhargava2004>,
    body_mass_kg: f64,
    recruitment: Recruitment,
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> MetabolicGoal<S, M, P, C>
where
    S: Clone,
    M: Clone,
    P: Clone,
    C: Clone,
{
    /// The goal on `model`: muscle masses from `F_max` and `L_ceopt`
    /// ([`muscle_mass_kg`]), slow-twitch fractions of the built-in muscles
    /// ([`slow_twitch_fraction`]); an error for a muscle without them or without
    /// [`Muscle::fiber_force_parts`].
    pub fn new(model: &GaitModel<S, M, P, C>) -> Result<Self, Error> {
        let mut energy = Vec::new();
        for i in 0..model.n_muscles() {
            let m = &model.muscle(i).muscle;
            let fst = slow_twitch_fraction(m.name()).ok_or_else(|| {
                Error::invalid(
                    "objective",
                    format!("metabolic, muscle {}", m.name()),
                    "no slow-twitch fibre fraction known for this muscle",
                )
            })?;
            if m.fiber_force_parts(1.0, 0.0, 0.5).is_none() {
                return Err(Error::invalid(
                    "objective",
                    format!("metabolic, muscle {}", m.name()),
                    "the muscle model does not expose its fibre force parts",
                ));
            }
            energy.push(Bhargava2004::new(
                muscle_mass_kg(m.max_isometric_force_n(), m.optimal_fiber_length_m()),
                fst,
            ));
        }
        Ok(Self {
            model: model.clone(),
            energy,
            body_mass_kg: model.skeleton.total_mass_kg(),
            recruitment: Recruitment::Excitation,
        })
    }

    /// The same goal with the fibres recruited by `recruitment` (default: the excitation).
    pub fn with_recruitment(self, recruitment: Recruitment) -> Self {
        Self {
            recruitment,
            ..self
        }
    }

    /// What recruits the fibres.
    pub fn recruitment(&self) -> Recruitment {
        self.recruitment
    }

    /// The rates (W) of muscle `i` at state `x` and excitations `u` (`None` if its fibre
    /// velocity cannot be found). With [`Recruitment::Activation`] `u` is not read.
    pub fn muscle_rates<D: musculo_core::Scalar>(
        &self,
        i: usize,
        x: &[D],
        u: &[D],
    ) -> Option<musculo_core::metabolics::EnergyRates<D>> {
        let l = self.model.layout();
        let pm = self.model.muscle(i);
        let lmt = pm.path.length(&l.angles_of(i).map(|j| x[j]));
        let (lce, a) = (x[l.lce() + i], x[l.act() + i]);
        let v = pm.muscle.fiber_velocity(lce, lmt, a)?;
        let parts = pm.muscle.fiber_force_parts(lce, v, a)?;
        let fmax = pm.muscle.max_isometric_force_n();
        Some(self.energy[i].rates(&EnergyInput {
            // Bhargava et al. 2004 Eq. 3-4's recruitment signal
            excitation: match self.recruitment {
                Recruitment::Excitation => u[i],
                Recruitment::Activation => a,
            },
            normalised_fiber_length: lce,
            fiber_velocity_m_s: v * pm.muscle.optimal_fiber_length_m(),
            active_force_n: parts.active * fmax,
            passive_force_n: parts.passive * fmax,
            isometric_force_n: parts.isometric * fmax,
        }))
    }
}

/// One muscle's term of a [`MetabolicGoal`] (`E_i / m_body`): a running cost of its own, so
/// that its second derivatives are taken in its six inputs only (the leg's three joint
/// angles, its fibre length, activation and, with [`Recruitment::Excitation`], excitation).
#[derive(Clone)]
struct MuscleEnergy<S, M, P, C> {
    goal: std::sync::Arc<MetabolicGoal<S, M, P, C>>,
    muscle: usize,
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> RunningCost
    for MuscleEnergy<S, M, P, C>
where
    S: Clone,
    M: Clone,
    P: Clone,
    C: Clone,
{
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D]) -> D {
        match self.goal.muscle_rates(self.muscle, x, u) {
            Some(r) => r.total * (1.0 / self.goal.body_mass_kg),
            None => D::from(f64::NAN),
        }
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        let l = self.goal.model.layout();
        let i = self.muscle;
        let mut d: Vec<usize> = l.angles_of(i).to_vec();
        d.extend([l.lce() + i, l.act() + i]);
        if self.goal.recruitment == Recruitment::Excitation {
            d.push(l.n_states() + i);
        }
        Some(d)
    }
}

impl<S, M, P, C> Goal<S, M, P, C> for MetabolicGoal<S, M, P, C>
where
    S: Skeleton + Clone + 'static,
    M: Muscle + Clone + 'static,
    P: MusclePath + Clone + 'static,
    C: ContactModel + Clone + 'static,
{
    fn name(&self) -> String {
        match self.recruitment {
            Recruitment::Excitation => "metabolic",
            Recruitment::Activation => "metabolic_activation",
        }
        .into()
    }
    fn integrand(&self, x: &[f64], _xdot: &[f64], u: &[f64]) -> f64 {
        (0..self.energy.len())
            .map(|i| self.muscle_rates(i, x, u).map_or(f64::NAN, |r| r.total))
            .sum::<f64>()
            / self.body_mass_kg
    }
    fn add_to<'a>(
        &self,
        mut ocp: PredictionOcp<'a, S, M, P, C>,
        weight: f64,
    ) -> PredictionOcp<'a, S, M, P, C> {
        let goal = std::sync::Arc::new(self.clone());
        for muscle in 0..self.energy.len() {
            ocp = ocp.add_running_cost(
                weight,
                MuscleEnergy {
                    goal: goal.clone(),
                    muscle,
                },
            );
        }
        ocp
    }
}

/// Squared passive joint moments over the body mass, mean over the legs' joints.
#[derive(Clone)]
struct PassiveGoal<S, M, P, C> {
    model: GaitModel<S, M, P, C>,
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> RunningCost for PassiveGoal<S, M, P, C>
where
    S: Clone,
    M: Clone,
    P: Clone,
    C: Clone,
{
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], _u: &[D], _p: &[D]) -> D {
        let l = self.model.layout();
        let n = l.n_dof;
        let mut q = vec![D::from(0.0); n];
        self.model
            .skeleton
            .add_passive_forces(&x[..n], &x[n..2 * n], &mut q);
        let joints: Vec<usize> = l
            .legs
            .iter()
            .flat_map(|leg| [leg.hip, leg.knee, leg.ankle])
            .collect();
        let m = self.model.skeleton.total_mass_kg();
        let mut s = D::from(0.0);
        for &j in &joints {
            let t = q[j] * (1.0 / m);
            s += t * t;
        }
        s * (1.0 / joints.len() as f64)
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some((0..2 * self.model.layout().n_dof).collect())
    }
}

/// Squared activation rates `da/dt = g(a, u)` (the activation dynamics), mean over the muscles.
#[derive(Clone)]
struct ActivationRateGoal<S, M, P, C> {
    model: GaitModel<S, M, P, C>,
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> RunningCost
    for ActivationRateGoal<S, M, P, C>
where
    S: Clone,
    M: Clone,
    P: Clone,
    C: Clone,
{
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D]) -> D {
        let l = self.model.layout();
        let n = l.n_muscles();
        let mut s = D::from(0.0);
        for i in 0..n {
            let r = self
                .model
                .muscle(i)
                .muscle
                .activation_rate(x[l.act() + i], u[i]);
            s += r * r;
        }
        s * (1.0 / n as f64)
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        let l = self.model.layout();
        let mut d: Vec<usize> = (l.act()..l.act() + l.n_muscles()).collect();
        d.extend(l.n_states()..l.n_states() + l.n_muscles());
        Some(d)
    }
}

/// Squared angular accelerations: the mean over the skeleton's rotational coordinates (all but
/// its root translations) of `(d q'_j / dt)^2`, `d q'_j / dt` the state derivative of the speed
/// (a running cost of the state rates: the transcription supplies the backward difference
/// quotient of the interval ending at the node, the acceleration the defect imposes). Falisse
/// et al. (J R Soc Interface 2019) include the joint accelerations in their gait objective.
#[derive(Clone)]
struct AccelerationGoal {
    /// State indices of the rotational coordinates' speeds.
    speeds: Vec<usize>,
}

impl AccelerationGoal {
    fn new<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
        model: &GaitModel<S, M, P, C>,
    ) -> Self {
        let l = model.layout();
        let speeds = (0..l.n_dof)
            .filter(|j| !l.root_translations.contains(j))
            .map(|j| l.qd() + j)
            .collect();
        Self { speeds }
    }
}

impl RunningCost for AccelerationGoal {
    /// Without the state rates there is no acceleration: NaN (the transcription and
    /// [`goal_values`] call [`RunningCost::eval_with_rates`]).
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], _u: &[D], _p: &[D]) -> D {
        D::from(f64::NAN)
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some(Vec::new())
    }
    fn rate_dependencies(&self) -> Vec<usize> {
        self.speeds.clone()
    }
    fn eval_with_rates<D: DualNum<Primitive = f64> + Copy>(
        &self,
        _node: usize,
        _n_intervals: usize,
        _x: &[D],
        xdot: &[D],
        _u: &[D],
        _p: &[D],
    ) -> D {
        let mut s = D::from(0.0);
        for &i in &self.speeds {
            s += xdot[i] * xdot[i];
        }
        s * (1.0 / self.speeds.len().max(1) as f64)
    }
}

/// Threshold of the [`GoalKind::Impact`] goal: the summed vertical ground reaction force of both feet
/// in body weights above which it penalises (SCONE's gait scenarios, `ReactionForceMeasure
/// { max = 1.5 }`; Veerkamp et al. 2021's foot-ground impact criterion).
pub const IMPACT_THRESHOLD_BW: f64 = 1.5;

/// Width of the smoothed hinge of the [`GoalKind::Impact`] goal (body weights): the penalty is
/// `z^3/e^2 - z^4/(2 e^3)` for `0 <= z <= e` and `z - e/2` above (`z` the load above the
/// threshold), twice continuously differentiable, exactly zero at or below the threshold.
pub const IMPACT_BAND_BW: f64 = 0.05;

/// The foot-ground impact goal: the smoothed excess of the feet's summed vertical ground reaction force
/// over [`IMPACT_THRESHOLD_BW`], in body weights (SCONE's `ReactionForceMeasure` with an
/// absolute penalty; Veerkamp et al., J Biomech 2021).
#[derive(Clone)]
pub struct ImpactGoal<S, M, P, C> {
    model: GaitModel<S, M, P, C>,
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> ImpactGoal<S, M, P, C>
where
    S: Clone,
    M: Clone,
    P: Clone,
    C: Clone,
{
    /// The goal on `model`.
    pub fn new(model: &GaitModel<S, M, P, C>) -> Self {
        Self {
            model: model.clone(),
        }
    }
}

/// The [`GoalKind::Impact`] goal's penalty of a load `load_bw` (body weights; the goal's load
/// is [`GaitModel::vertical_grf_bw`]): the smoothed
/// hinge above [`IMPACT_THRESHOLD_BW`] with band `band_bw` (the goal's is [`IMPACT_BAND_BW`]).
pub fn impact_penalty<D: DualNum<Primitive = f64> + Copy>(load_bw: D, band_bw: f64) -> D {
    let e = band_bw;
    let z = load_bw - IMPACT_THRESHOLD_BW;
    if z.re() <= 0.0 {
        D::from(0.0)
    } else if z.re() < e {
        z * z * z * (1.0 / (e * e)) - z * z * z * z * (1.0 / (2.0 * e * e * e))
    } else {
        z - 0.5 * e
    }
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> RunningCost for ImpactGoal<S, M, P, C>
where
    S: Clone,
    M: Clone,
    P: Clone,
    C: Clone,
{
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], _u: &[D], _p: &[D]) -> D {
        let n = self.model.layout().n_dof;
        // The load in f64 first: below the threshold the penalty and all its derivatives are
        // exactly zero, and most nodes are there.
        let q: Vec<f64> = x[..n].iter().map(|v| v.re()).collect();
        let qd: Vec<f64> = x[n..2 * n].iter().map(|v| v.re()).collect();
        if self.model.vertical_grf_bw(&q, &qd) <= IMPACT_THRESHOLD_BW {
            return D::from(0.0);
        }
        impact_penalty(
            self.model.vertical_grf_bw(&x[..n], &x[n..2 * n]),
            IMPACT_BAND_BW,
        )
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some((0..2 * self.model.layout().n_dof).collect())
    }
}
