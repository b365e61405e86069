//! Changed passive joint parameters of the built-in skeletons: the hip, knee and ankle of both
//! legs (docs/model.md, "Passive joint moments").
//!
//! Every one of the six joints has the passive moment
//! `M = -k phi - b phi' + K2 (phi_min - phi)^2 [phi < phi_min] - K2 (phi - phi_max)^2 [phi > phi_max]`
//! ([`lowlimb_dyn::PassiveJointParams`]; the values of gait2de, model-notes section 3). A
//! [`JointOverride`] reads from `joints.PARAM=VALUE`, as a foot's
//! [`crate::foot::FootOverride`] does:
//!
//! | text | what | unit | built-in (gait2de) | must be |
//! |---|---|---|---|---|
//! | `joints.stiffness` | `k`, the linear stiffness about `phi = 0` | N m/rad | 1 | >= 0 |
//! | `joints.damping` | `b`, the linear damping | N m s/rad | 1 | >= 0 |
//! | `joints.limit_stiffness` | `K2`, outside the range of motion | N m/rad^2 | 10000 | >= 0 |
//! | `joints.hip_min`, `joints.hip_max` | the hip flexion range `phi_min`, `phi_max` | deg | -30, 160 | min < max |
//! | `joints.knee_min`, `joints.knee_max` | the knee flexion range | deg | 0, 160 (gait2de: 5, 160) | min < max |
//! | `joints.ankle_min`, `joints.ankle_max` | the ankle dorsiflexion range | deg | -60, 60 | min < max |
//!
//! For scale: PredSim, the 3D framework of Falisse et al. (J R Soc Interface 2019; PLoS One
//! 2022), damps every joint with `b = 0.1` N m s/rad and no linear stiffness
//! (`S.subject.damping_coefficient_all_dofs`, `stiffness_coefficient_all_dofs`);
//! docs/objectives.md, "Joint damping", measures what it does to the realistic preset's gait.
//! The MTP joint of the foot with toes has its own passive moment (`mtp.*` of
//! [`crate::foot`]).
//!
//! The skeleton's own validation ([`lowlimb_dyn::PassiveJointParams::validate`]) checks the
//! signs, so a bad value is an error that names the override and the field.
//! [`crate::GaitModel::joint_overrides`] records what a model was built with, so that a
//! result's `summary.json` lets the other commands rebuild it.

use crate::foot::{last_per_key, parse_assignment};
use crate::ModelError;
use lowlimb_dyn::{FootWithToes, PassiveJointParams, SevenSegment, SkeletonError};

/// A skeleton whose hip, knee and ankle have the passive moments of
/// [`PassiveJointParams`]: what [`crate::GaitModel::with_joint_overrides`] changes. Both
/// built-in skeletons are such skeletons.
pub trait PassiveJoints: Sized {
    /// The passive joint parameters.
    fn passive_joints(&self) -> &PassiveJointParams;
    /// The same skeleton with other passive joint parameters (validated).
    fn with_passive_joints(self, p: PassiveJointParams) -> Result<Self, SkeletonError>;
}

impl PassiveJoints for SevenSegment {
    fn passive_joints(&self) -> &PassiveJointParams {
        self.passive()
    }
    fn with_passive_joints(self, p: PassiveJointParams) -> Result<Self, SkeletonError> {
        self.with_passive(p)
    }
}

impl PassiveJoints for FootWithToes {
    fn passive_joints(&self) -> &PassiveJointParams {
        self.passive()
    }
    fn with_passive_joints(self, p: PassiveJointParams) -> Result<Self, SkeletonError> {
        self.with_passive(p)
    }
}

/// A passive joint parameter that a [`JointOverride`] can set (the same on all six joints).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum JointParam {
    /// The linear stiffness `k` (N m/rad).
    Stiffness,
    /// The linear damping `b` (N m s/rad).
    Damping,
    /// The quadratic stiffness `K2` outside the range of motion (N m/rad^2).
    LimitStiffness,
    /// The lower end of the hip flexion range (deg).
    HipMin,
    /// The upper end of the hip flexion range (deg).
    HipMax,
    /// The lower end of the knee flexion range (deg): where the extension stop begins.
    KneeMin,
    /// The upper end of the knee flexion range (deg).
    KneeMax,
    /// The lower end of the ankle dorsiflexion range (deg).
    AnkleMin,
    /// The upper end of the ankle dorsiflexion range (deg).
    AnkleMax,
}

impl JointParam {
    /// Every parameter, in the order results record them.
    pub const ALL: [JointParam; 9] = [
        JointParam::Stiffness,
        JointParam::Damping,
        JointParam::LimitStiffness,
        JointParam::HipMin,
        JointParam::HipMax,
        JointParam::KneeMin,
        JointParam::KneeMax,
        JointParam::AnkleMin,
        JointParam::AnkleMax,
    ];

    /// Its name in `joints.PARAM=VALUE`.
    pub fn name(self) -> &'static str {
        match self {
            JointParam::Stiffness => "joints.stiffness",
            JointParam::Damping => "joints.damping",
            JointParam::LimitStiffness => "joints.limit_stiffness",
            JointParam::HipMin => "joints.hip_min",
            JointParam::HipMax => "joints.hip_max",
            JointParam::KneeMin => "joints.knee_min",
            JointParam::KneeMax => "joints.knee_max",
            JointParam::AnkleMin => "joints.ankle_min",
            JointParam::AnkleMax => "joints.ankle_max",
        }
    }

    /// Its unit.
    pub fn unit(self) -> &'static str {
        match self {
            JointParam::Stiffness => "N m/rad",
            JointParam::Damping => "N m s/rad",
            JointParam::LimitStiffness => "N m/rad^2",
            _ => "deg",
        }
    }

    /// The field of [`PassiveJointParams::validate`]'s errors that it sets.
    pub fn field(self) -> &'static str {
        match self {
            JointParam::Stiffness => "passive.stiffness_nm_per_rad",
            JointParam::Damping => "passive.damping_nms_per_rad",
            JointParam::LimitStiffness => "passive.limit_stiffness_nm_per_rad2",
            JointParam::HipMin | JointParam::HipMax => "passive.hip_range_rad",
            JointParam::KneeMin | JointParam::KneeMax => "passive.knee_range_rad",
            JointParam::AnkleMin | JointParam::AnkleMax => "passive.ankle_range_rad",
        }
    }

    /// Sets it in the passive joint parameters (a range end given in deg is stored in rad).
    pub fn set(self, p: &mut PassiveJointParams, value: f64) {
        let rad = value.to_radians();
        match self {
            JointParam::Stiffness => p.stiffness_nm_per_rad = value,
            JointParam::Damping => p.damping_nms_per_rad = value,
            JointParam::LimitStiffness => p.limit_stiffness_nm_per_rad2 = value,
            JointParam::HipMin => p.hip_range_rad[0] = rad,
            JointParam::HipMax => p.hip_range_rad[1] = rad,
            JointParam::KneeMin => p.knee_range_rad[0] = rad,
            JointParam::KneeMax => p.knee_range_rad[1] = rad,
            JointParam::AnkleMin => p.ankle_range_rad[0] = rad,
            JointParam::AnkleMax => p.ankle_range_rad[1] = rad,
        }
    }
}

impl std::str::FromStr for JointParam {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        JointParam::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown joint parameter '{s}'; expected one of {}",
                    JointParam::ALL.map(JointParam::name).join(", ")
                )
            })
    }
}

/// One changed passive joint parameter, on the hip, knee and ankle of both legs:
/// `joints.PARAM=VALUE`, e.g. `joints.damping=0.1` (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq)]
pub struct JointOverride {
    /// The parameter.
    pub param: JointParam,
    /// Its new value (in [`JointParam::unit`]).
    pub value: f64,
}

impl JointOverride {
    /// The overrides with, for every parameter, only the last one given, in
    /// [`JointParam::ALL`] order: what a result records.
    pub fn effective(overrides: &[JointOverride]) -> Vec<JointOverride> {
        last_per_key(overrides, |o| o.param)
    }

    /// `p` with this override's value set, validated: a value the skeleton refuses is an
    /// error naming the override and the field.
    pub fn apply(&self, p: &PassiveJointParams) -> Result<PassiveJointParams, ModelError> {
        Self::apply_all(std::slice::from_ref(self), p)
    }

    /// `p` with `overrides` set in order (a later value of a parameter wins), then validated
    /// once: a range whose two ends are given (`joints.ankle_max=80 joints.ankle_min=70`) is
    /// checked as a whole, whatever the order, so that a result's record (in
    /// [`JointParam::ALL`] order) rebuilds what the command line gave. A value the skeleton
    /// refuses is an error naming the field and the last override that sets it (a range in
    /// deg, the unit given).
    pub fn apply_all(
        overrides: &[JointOverride],
        p: &PassiveJointParams,
    ) -> Result<PassiveJointParams, ModelError> {
        let mut p = p.clone();
        for o in overrides {
            o.param.set(&mut p, o.value);
        }
        p.validate().map_err(|e| {
            let field = match &e {
                SkeletonError::BadRange { field, .. }
                | SkeletonError::Negative { field, .. }
                | SkeletonError::NotPositive { field, .. }
                | SkeletonError::NotFinite { field, .. } => field.clone(),
                _ => String::new(),
            };
            let culprit = overrides
                .iter()
                .rev()
                .find(|o| o.param.field() == field)
                .or(overrides.last());
            let Some(o) = culprit else {
                return ModelError::Joint {
                    text: String::new(),
                    reason: e.to_string(),
                };
            };
            match e {
                SkeletonError::BadRange {
                    field,
                    lower,
                    upper,
                } if o.param.unit() == "deg" => o.error(format!(
                    "{field}: the range would be {:.6} to {:.6} deg; its lower end must be below \
                     its upper end",
                    lower.to_degrees(),
                    upper.to_degrees()
                )),
                e => o.error(e),
            }
        })?;
        Ok(p)
    }

    /// An error about this override.
    pub(crate) fn error(&self, reason: impl std::fmt::Display) -> ModelError {
        ModelError::Joint {
            text: self.to_string(),
            reason: reason.to_string(),
        }
    }
}

impl std::fmt::Display for JointOverride {
    /// `joints.PARAM=VALUE`, the value written so that it reads back to the same `f64`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={}", self.param.name(), self.value)
    }
}

impl std::str::FromStr for JointOverride {
    type Err = ModelError;
    fn from_str(text: &str) -> Result<Self, ModelError> {
        let (param, value) = parse_assignment::<JointParam>(
            text,
            "joints.PARAM=VALUE, e.g. joints.damping=0.1",
            |p| (p.name(), p.unit()),
        )
        .map_err(|reason| ModelError::Joint {
            text: text.to_string(),
            reason,
        })?;
        Ok(JointOverride { param, value })
    }
}
