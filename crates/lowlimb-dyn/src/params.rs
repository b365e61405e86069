//! Segment and joint parameters of the 7-segment model (Table 1 and the decisions of docs/model.md).

use crate::error::{finite, non_negative, positive, SkeletonError};
use serde::{Deserialize, Serialize};

/// Inertial and geometric data of one rigid segment.
///
/// The segment frame has its origin at the proximal joint (the hip for the trunk and thighs, the
/// knee for the shanks, the ankle for the feet). In the standing posture (all angles zero) its
/// axes are parallel to the world's: `x` forward, `y` up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SegmentParams {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Length from the proximal to the distal joint (m); for the trunk the drawn length only,
    /// for the foot its length heel to toe.
    pub length_m: f64,
    /// Centre of mass in the segment frame (m).
    pub com_m: [f64; 2],
    /// Moment of inertia about the centre of mass (kg m^2).
    pub inertia_kg_m2: f64,
}

impl SegmentParams {
    fn validate(&self, name: &str) -> Result<(), SkeletonError> {
        positive(&format!("{name}.mass_kg"), self.mass_kg)?;
        positive(&format!("{name}.length_m"), self.length_m)?;
        finite(&format!("{name}.com_m[0]"), self.com_m[0])?;
        finite(&format!("{name}.com_m[1]"), self.com_m[1])?;
        positive(&format!("{name}.inertia_kg_m2"), self.inertia_kg_m2)?;
        Ok(())
    }
}

/// Where the sole is, in the foot frame (origin at the ankle, `x` forward, `y` up in standing).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SoleGeometry {
    /// Heel `x` (m), negative: behind the ankle.
    pub heel_x_m: f64,
    /// Toe `x` (m), positive.
    pub toe_x_m: f64,
    /// Sole `y` (m), negative: minus the ankle height (Table 1 foot height).
    pub sole_y_m: f64,
}

/// The whole body: trunk (head-arms-trunk by default), thigh, shank and foot (same for both legs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyParams {
    /// Trunk segment (above the hip).
    pub trunk: SegmentParams,
    /// Thigh, hip to knee.
    pub thigh: SegmentParams,
    /// Shank, knee to ankle.
    pub shank: SegmentParams,
    /// Foot, with its origin at the ankle.
    pub foot: SegmentParams,
    /// Sole geometry in the foot frame.
    pub sole: SoleGeometry,
    /// Body height the data stand for (m), informative.
    pub body_height_m: f64,
}

/// Winter (2009), *Biomechanics and Motor Control of Human Movement*, 4th ed., Table 4.1:
/// centre-of-mass fraction from the proximal end and radius of gyration about the CM, as fractions
/// of segment length.
pub mod winter {
    /// Thigh CM from the hip / length.
    pub const THIGH_COM: f64 = 0.433;
    /// Thigh radius of gyration / length.
    pub const THIGH_GYRATION: f64 = 0.323;
    /// Shank (leg) CM from the knee / length.
    pub const SHANK_COM: f64 = 0.433;
    /// Shank radius of gyration / length.
    pub const SHANK_GYRATION: f64 = 0.302;
    /// Foot radius of gyration / length.
    pub const FOOT_GYRATION: f64 = 0.475;
    /// HAT (head-arms-trunk) length, greater trochanter to glenohumeral joint, / body height
    /// (Winter Fig. 4.1: 0.818 H - 0.530 H).
    pub const HAT_LENGTH_PER_HEIGHT: f64 = 0.288;
    /// HAT CM from the hip / HAT length.
    pub const HAT_COM: f64 = 0.626;
    /// HAT radius of gyration / HAT length.
    pub const HAT_GYRATION: f64 = 0.496;
}

/// Table 1 of the paper (GB-10000-88, male 26-35 years, 1.775 m, 70 kg).
pub mod table1 {
    /// Trunk mass (kg): upper + lower trunk without head, neck and arms.
    pub const TRUNK_MASS_KG: f64 = 29.82;
    /// Trunk height (m).
    pub const TRUNK_HEIGHT_M: f64 = 0.635;
    /// Thigh mass (kg) and length (m).
    pub const THIGH_MASS_KG: f64 = 9.8;
    /// Thigh length (m).
    pub const THIGH_LENGTH_M: f64 = 0.495;
    /// Calf mass (kg).
    pub const SHANK_MASS_KG: f64 = 2.8;
    /// Calf length (m).
    pub const SHANK_LENGTH_M: f64 = 0.397;
    /// Foot mass (kg).
    pub const FOOT_MASS_KG: f64 = 1.05;
    /// Foot length (m).
    pub const FOOT_LENGTH_M: f64 = 0.261;
    /// Foot height = ankle height above the sole (m).
    pub const FOOT_HEIGHT_M: f64 = 0.076;
    /// Stated body mass (kg).
    pub const BODY_MASS_KG: f64 = 70.0;
    /// Stated body height (m).
    pub const BODY_HEIGHT_M: f64 = 1.775;
    /// Fraction of the foot length behind the ankle (heel to ankle), docs/model.md.
    pub const HEEL_FRACTION: f64 = 0.25;
}

impl BodyParams {
    /// The built-in default subject: Table 1 legs, and a head-arms-trunk segment of
    /// `70 - 2 (9.8 + 2.8 + 1.05) = 42.7 kg` so that the body weighs the stated 70 kg
    /// (docs/model.md "body mass"). CM positions and inertias from Winter's Table 4.1.
    pub fn paper_default() -> Self {
        use table1::*;
        let legs = 2.0 * (THIGH_MASS_KG + SHANK_MASS_KG + FOOT_MASS_KG);
        Self::with_trunk_mass(BODY_MASS_KG - legs)
    }

    /// Table 1 read literally: trunk 29.82 kg, body 57.1 kg (the paper's inconsistent total).
    pub fn paper_table1_literal() -> Self {
        Self::with_trunk_mass(table1::TRUNK_MASS_KG)
    }

    /// Table 1 legs and Winter HAT geometry with the given trunk mass (kg).
    pub fn with_trunk_mass(trunk_mass_kg: f64) -> Self {
        use table1::*;
        use winter::*;
        let hat_len = HAT_LENGTH_PER_HEIGHT * BODY_HEIGHT_M;
        let heel = -HEEL_FRACTION * FOOT_LENGTH_M;
        let toe = heel + FOOT_LENGTH_M;
        Self {
            trunk: SegmentParams {
                mass_kg: trunk_mass_kg,
                length_m: TRUNK_HEIGHT_M,
                com_m: [0.0, HAT_COM * hat_len],
                inertia_kg_m2: trunk_mass_kg * (HAT_GYRATION * hat_len).powi(2),
            },
            thigh: SegmentParams {
                mass_kg: THIGH_MASS_KG,
                length_m: THIGH_LENGTH_M,
                com_m: [0.0, -THIGH_COM * THIGH_LENGTH_M],
                inertia_kg_m2: THIGH_MASS_KG * (THIGH_GYRATION * THIGH_LENGTH_M).powi(2),
            },
            shank: SegmentParams {
                mass_kg: SHANK_MASS_KG,
                length_m: SHANK_LENGTH_M,
                com_m: [0.0, -SHANK_COM * SHANK_LENGTH_M],
                inertia_kg_m2: SHANK_MASS_KG * (SHANK_GYRATION * SHANK_LENGTH_M).powi(2),
            },
            foot: SegmentParams {
                mass_kg: FOOT_MASS_KG,
                length_m: FOOT_LENGTH_M,
                // geometric centre of the foot block (the paper's CM assumption), docs/model.md
                com_m: [0.5 * (heel + toe), -0.5 * FOOT_HEIGHT_M],
                inertia_kg_m2: FOOT_MASS_KG * (FOOT_GYRATION * FOOT_LENGTH_M).powi(2),
            },
            sole: SoleGeometry {
                heel_x_m: heel,
                toe_x_m: toe,
                sole_y_m: -FOOT_HEIGHT_M,
            },
            body_height_m: BODY_HEIGHT_M,
        }
    }

    /// Total body mass (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.trunk.mass_kg + 2.0 * (self.thigh.mass_kg + self.shank.mass_kg + self.foot.mass_kg)
    }

    /// Hip height above the sole in standing (m).
    pub fn standing_hip_height_m(&self) -> f64 {
        self.thigh.length_m + self.shank.length_m - self.sole.sole_y_m
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        self.trunk.validate("trunk")?;
        self.thigh.validate("thigh")?;
        self.shank.validate("shank")?;
        self.foot.validate("foot")?;
        finite("sole.heel_x_m", self.sole.heel_x_m)?;
        finite("sole.toe_x_m", self.sole.toe_x_m)?;
        finite("sole.sole_y_m", self.sole.sole_y_m)?;
        if self.sole.heel_x_m >= self.sole.toe_x_m {
            return Err(SkeletonError::BadRange {
                field: "sole.heel_x_m..sole.toe_x_m".into(),
                lower: self.sole.heel_x_m,
                upper: self.sole.toe_x_m,
            });
        }
        positive("body_height_m", self.body_height_m)?;
        Ok(())
    }
}

/// Passive joint moments (the paper is silent; values of gait2de, model-notes section 3):
/// `M = -k phi - b phi' + K2 (phi_min - phi)^2 [phi < phi_min] - K2 (phi - phi_max)^2 [phi > phi_max]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PassiveJointParams {
    /// Linear stiffness about zero (N m/rad); default 1.
    pub stiffness_nm_per_rad: f64,
    /// Linear damping (N m s/rad); default 1.
    pub damping_nms_per_rad: f64,
    /// Quadratic stiffness outside the range of motion (N m/rad^2); default 10000.
    pub limit_stiffness_nm_per_rad2: f64,
    /// Hip flexion range (rad); default -30..160 deg.
    pub hip_range_rad: [f64; 2],
    /// Knee flexion range (rad); default 0..160 deg.
    pub knee_range_rad: [f64; 2],
    /// Ankle dorsiflexion range (rad); default -60..60 deg.
    pub ankle_range_rad: [f64; 2],
}

impl Default for PassiveJointParams {
    fn default() -> Self {
        let d = std::f64::consts::PI / 180.0;
        Self {
            stiffness_nm_per_rad: 1.0,
            damping_nms_per_rad: 1.0,
            limit_stiffness_nm_per_rad2: 10_000.0,
            hip_range_rad: [-30.0 * d, 160.0 * d],
            knee_range_rad: [0.0, 160.0 * d],
            ankle_range_rad: [-60.0 * d, 60.0 * d],
        }
    }
}

impl PassiveJointParams {
    /// No passive moments at all (for energy tests).
    pub fn none() -> Self {
        Self {
            stiffness_nm_per_rad: 0.0,
            damping_nms_per_rad: 0.0,
            limit_stiffness_nm_per_rad2: 0.0,
            ..Self::default()
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), SkeletonError> {
        non_negative("passive.stiffness_nm_per_rad", self.stiffness_nm_per_rad)?;
        non_negative("passive.damping_nms_per_rad", self.damping_nms_per_rad)?;
        non_negative(
            "passive.limit_stiffness_nm_per_rad2",
            self.limit_stiffness_nm_per_rad2,
        )?;
        for (name, r) in [
            ("passive.hip_range_rad", self.hip_range_rad),
            ("passive.knee_range_rad", self.knee_range_rad),
            ("passive.ankle_range_rad", self.ankle_range_rad),
        ] {
            finite(name, r[0])?;
            finite(name, r[1])?;
            if r[0] >= r[1] {
                return Err(SkeletonError::BadRange {
                    field: name.into(),
                    lower: r[0],
                    upper: r[1],
                });
            }
        }
        Ok(())
    }
}
