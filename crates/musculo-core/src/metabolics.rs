//! Metabolic energy rate of a muscle: the model of Bhargava, Pandy & Anderson (2004, "A
//! phenomenological model for estimating metabolic energy consumption in muscle contraction",
//! J Biomech 37:81-88), with the conventions of OpenSim's `Bhargava2004MuscleMetabolicsProbe`
//! (no negative mechanical work rate; the total rate never below zero; the total heat rate never
//! below 1 W/kg), written once over [`Scalar`] and smoothed so that its gradient is continuous.
//!
//! Per muscle, with excitation `u`, slow-twitch fraction `f_ST` (`f_FT = 1 - f_ST`) and mass
//! `m`, recruitment `u_ST = sin(pi u / 2)`, `u_FT = 1 - cos(pi u / 2)` (Bhargava Eq. 3-4):
//! * activation heat `A = m (A_ST f_ST u_ST + A_FT f_FT u_FT)`, `A_ST = 40`, `A_FT = 133` W/kg
//!   (the decay function is taken as 1, as in OpenSim and in Falisse et al. 2019);
//! * maintenance heat `M = m L(l) (M_ST f_ST u_ST + M_FT f_FT u_FT)`, `M_ST = 74`,
//!   `M_FT = 111` W/kg, `L(l)` OpenSim's piecewise-linear dependence on the normalised fibre
//!   length (0.5 up to `l = 0.5`, `l` up to 1, `3 - 2 l` up to 1.5, then 0);
//! * shortening heat `S = -alpha v` (`v` the fibre velocity in m/s, shortening < 0) with
//!   `alpha = 0.16 F_iso + 0.18 F` shortening and `alpha = 0.157 F` lengthening, `F` the fibre
//!   force (contractile plus parallel elastic), `F_iso` the isometric force at the current
//!   activation and length;
//! * mechanical work rate `W = -F_CE v` while shortening, 0 while lengthening (`F_CE` the
//!   contractile force);
//! * if `A + M + S + W < 0`, `S` is raised until the total is 0; then the heat rate
//!   `A + M + S` is raised to at least `1 W/kg * m`. The rate is that heat plus `W`.
//!
//! **Smoothing** (so that Newton-type solvers see a continuous gradient): every `max(x, y)`
//! above is [`crate::smooth_max`] (the kinks of `L(l)` with a band of 0.01, the velocity
//! switches with [`VELOCITY_BAND_M_S`], the floors with [`POWER_BAND_W_KG`] times the muscle
//! mass), and the switch of `alpha` at `v = 0` is the blend `s = (1 + tanh(v / 0.01 m/s)) / 2`.
//! At the kink `l = 1` the smoothing lowers `L` by 0.005 (0.5 %); elsewhere by less. The bands
//! are wide enough for Newton's method (with 1e-3 m/s and 0.01 W/kg a 100-node prediction did
//! not converge in 3,000 iterations) and narrow against walking's fibre velocities (0.1-0.5 m/s)
//! and muscle heat rates (10-100 W/kg).

use crate::{smooth_max, Scalar};

/// Width of the smoothed velocity switches (m/s): fibre velocities within about this of zero
/// blend shortening and lengthening.
pub const VELOCITY_BAND_M_S: f64 = 0.01;

/// Width of the smoothed floors of the total and heat rates (W per kg of muscle).
pub const POWER_BAND_W_KG: f64 = 0.2;

/// Specific tension (Pa) for muscle masses: 0.25 MPa (Umberger, Gerritsen & Martin 2003; as in
/// OpenSim's metabolic probes).
pub const SPECIFIC_TENSION_PA: f64 = 0.25e6;

/// Density of muscle (kg/m^3): 1059.7 (Ward & Lieber 2005; OpenSim's default).
pub const MUSCLE_DENSITY_KG_M3: f64 = 1059.7;

/// Muscle mass (kg) from `F_max` (N) and `L_ceopt` (m): physiological cross-section
/// `F_max / sigma` times density times optimal fibre length.
pub fn muscle_mass_kg(max_isometric_force_n: f64, optimal_fiber_length_m: f64) -> f64 {
    max_isometric_force_n / SPECIFIC_TENSION_PA * MUSCLE_DENSITY_KG_M3 * optimal_fiber_length_m
}

/// Slow-twitch fibre fraction of the built-in (lumped) muscles, from the compilation of
/// Uchida et al. (2016, PLoS One 11:e0150378) of Johnson et al. (1973): psoas (iliopsoas)
/// 0.50, glutei (gluteus maximus) 0.55, hamstrings (biceps femoris long head) 0.5425, rectus
/// femoris 0.3865, vasti (vastus intermedius) 0.543, gastrocnemius (medial) 0.566, soleus
/// 0.803, tibialis anterior 0.70. `None` for other names.
pub fn slow_twitch_fraction(muscle: &str) -> Option<f64> {
    Some(match muscle {
        "psoas" => 0.50,
        "glutei" => 0.55,
        "hamstrings" => 0.5425,
        "rectus_femoris" => 0.3865,
        "vasti" => 0.543,
        "gastrocnemius" => 0.566,
        "soleus" => 0.803,
        "tibialis_anterior" => 0.70,
        _ => return None,
    })
}

/// What the energy model needs of one muscle at one instant (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyInput<D> {
    /// Neural excitation `u` in [0, 1].
    pub excitation: D,
    /// Fibre length over the optimal fibre length.
    pub normalised_fiber_length: D,
    /// Fibre velocity (m/s, shortening < 0).
    pub fiber_velocity_m_s: D,
    /// Contractile-element force (N).
    pub active_force_n: D,
    /// Parallel-elastic force (N).
    pub passive_force_n: D,
    /// Isometric force at the current activation and fibre length (N).
    pub isometric_force_n: D,
}

/// The rates of one muscle (W).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyRates<D> {
    /// Activation heat rate.
    pub activation: D,
    /// Maintenance heat rate.
    pub maintenance: D,
    /// Shortening/lengthening heat rate, after the floors.
    pub shortening: D,
    /// Mechanical work rate (positive work only).
    pub work: D,
    /// Total: heat rate plus work rate.
    pub total: D,
}

/// The parameters of [`Bhargava2004::rates`]: one muscle's mass and fibre composition and the
/// model's constants (defaults: Bhargava et al. 2004 and OpenSim).
#[derive(Debug, Clone, PartialEq)]
pub struct Bhargava2004 {
    /// Muscle mass (kg).
    pub mass_kg: f64,
    /// Slow-twitch fibre fraction in [0, 1].
    pub slow_twitch_fraction: f64,
    /// Activation heat constants, slow and fast twitch (W/kg): 40, 133.
    pub activation_w_kg: [f64; 2],
    /// Maintenance heat constants, slow and fast twitch (W/kg): 74, 111.
    pub maintenance_w_kg: [f64; 2],
    /// Least total heat rate (W/kg): 1.
    pub min_heat_rate_w_kg: f64,
}

impl Bhargava2004 {
    /// The model for a muscle of `mass_kg` with slow-twitch fraction `slow_twitch_fraction`.
    pub fn new(mass_kg: f64, slow_twitch_fraction: f64) -> Self {
        Self {
            mass_kg,
            slow_twitch_fraction,
            activation_w_kg: [40.0, 133.0],
            maintenance_w_kg: [74.0, 111.0],
            min_heat_rate_w_kg: 1.0,
        }
    }

    /// OpenSim's fibre-length dependence of the maintenance heat, smoothed (module docs).
    pub fn length_dependence<D: Scalar>(l: D) -> D {
        let eps = 0.01;
        let smooth_min = |x: D, y: D| -smooth_max(-x, -y, eps);
        smooth_max(
            smooth_min(smooth_max(l, D::from(0.5), eps), -(l * 2.0) + 3.0),
            D::from(0.0),
            eps,
        )
    }

    /// The rates of the muscle for `i` (module docs).
    pub fn rates<D: Scalar>(&self, i: &EnergyInput<D>) -> EnergyRates<D> {
        let m = self.mass_kg;
        let (fst, fft) = (self.slow_twitch_fraction, 1.0 - self.slow_twitch_fraction);
        let half_pi = std::f64::consts::FRAC_PI_2;
        let u_st = (i.excitation * half_pi).sin();
        let u_ft = -(i.excitation * half_pi).cos() + 1.0;
        let activation =
            (u_st * (self.activation_w_kg[0] * fst) + u_ft * (self.activation_w_kg[1] * fft)) * m;
        let maintenance = Self::length_dependence(i.normalised_fiber_length)
            * (u_st * (self.maintenance_w_kg[0] * fst) + u_ft * (self.maintenance_w_kg[1] * fft))
            * m;
        let v = i.fiber_velocity_m_s;
        let v_eps = VELOCITY_BAND_M_S;
        let force = i.active_force_n + i.passive_force_n;
        // tanh saturates (to 1e-17) beyond 20; dual tanh of large arguments would be NaN
        let x = v / v_eps;
        let lengthening = if x.re().abs() > 20.0 {
            D::from(if x.re() > 0.0 { 1.0 } else { 0.0 })
        } else {
            (x.tanh() + 1.0) * 0.5
        };
        let alpha_short = i.isometric_force_n * 0.16 + force * 0.18;
        let alpha = alpha_short + (force * 0.157 - alpha_short) * lengthening;
        let mut shortening = -(alpha * v);
        let work = i.active_force_n * smooth_max(-v, D::from(0.0), v_eps);
        let p_eps = POWER_BAND_W_KG * m;
        // the total may not be negative: raise the shortening heat
        let total = activation + maintenance + shortening + work;
        shortening += smooth_max(total, D::from(0.0), p_eps) - total;
        // the heat rate may not fall below its minimum
        let heat = activation + maintenance + shortening;
        let heat_floored = smooth_max(heat, D::from(self.min_heat_rate_w_kg * m), p_eps);
        shortening += heat_floored - heat;
        EnergyRates {
            activation,
            maintenance,
            shortening,
            work,
            total: heat_floored + work,
        }
    }
}
