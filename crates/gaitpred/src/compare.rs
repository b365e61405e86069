//! Results side by side: the right leg's hip, knee and ankle angles and both ground reaction
//! force components of several result directories, each against Winter's measured walking
//! (`gaitpred compare`; docs/outputs.md).
//!
//! A run is read from its files alone (`trajectory.csv` and, where present, `summary.json`), so
//! results of any skeleton, objective or version compare; no model is rebuilt. The agreement
//! with Winter is computed as for `summary.json` (`results::winter_agreement`: the run's curve
//! interpolated at Winter's cycle percents, Pearson `r` and RMS difference), here from the
//! written columns.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::results::{
    emg_timing_score, interp, reference_agreement, Agreement, EmgTiming, NamedCsv, Reference,
};
use crate::Error;
use serde::Deserialize;

/// The compared curves: trajectory.csv column, Winter's column (without `_mean`/`_sd`), name,
/// unit.
pub const CURVES: [(&str, &str, &str, &str); 5] = [
    ("hip_flexion_r_deg", "hip_flexion_deg", "hip_flexion", "deg"),
    (
        "knee_flexion_r_deg",
        "knee_flexion_deg",
        "knee_flexion",
        "deg",
    ),
    (
        "ankle_dorsiflexion_r_deg",
        "ankle_dorsiflexion_deg",
        "ankle_dorsiflexion",
        "deg",
    ),
    ("grf_vertical_r_bw", "grf_vertical_BW", "grf_vertical", "BW"),
    ("grf_fore_aft_r_bw", "grf_fore_aft_BW", "grf_fore_aft", "BW"),
];

/// Window of the stance-knee flexion peak (% of the cycle; Winter: 21.7 deg at 14 %).
pub const STANCE_KNEE_WINDOW: (f64, f64) = (0.0, 25.0);
/// Window of the loading-response vertical GRF peak (%; Winter: 1.10 BW at 14 %).
pub const LOADING_WINDOW: (f64, f64) = (0.0, 30.0);

/// The phases of the gait cycle (Perry & Burnfield, *Gait Analysis: Normal and Pathological
/// Function*, 2nd ed. 2010, ch. 2), in percent of the cycle from the same leg's heel strike:
/// name, abbreviation, start, end.
pub const PHASES: [(&str, &str, f64, f64); 7] = [
    ("loading_response", "LR", 0.0, 10.0),
    ("mid_stance", "MSt", 10.0, 30.0),
    ("terminal_stance", "TSt", 30.0, 50.0),
    ("pre_swing", "PSw", 50.0, 60.0),
    ("initial_swing", "ISw", 60.0, 73.0),
    ("mid_swing", "MSw", 73.0, 87.0),
    ("terminal_swing", "TSw", 87.0, 100.0),
];

/// A curve's difference from Winter's mean in one of the [`PHASES`]: the run's curve
/// interpolated at Winter's cycle percents inside the phase, from its start (included) to its
/// end (excluded), so that every sample belongs to one phase (100 %, the next heel strike, is
/// 0 % again and counts once, in the loading response).
#[derive(Clone, Debug, PartialEq)]
pub struct PhaseDifference {
    /// The phase's name ([`PHASES`]).
    pub phase: &'static str,
    /// Mean of run minus Winter (deg or BW): positive where the run's curve is above.
    pub mean_difference: f64,
    /// Root-mean-square difference (deg or BW).
    pub rms_difference: f64,
    /// How many of Winter's samples (every 2 %) the phase holds.
    pub samples: usize,
}

/// The differences of `y` (at cycle percents `pct`) from the reference column `col`, per phase;
/// `None` if the reference has no such column or a phase holds none of its samples.
pub fn phase_differences(
    r: &Reference,
    col: &str,
    pct: &[f64],
    y: &[f64],
) -> Option<Vec<PhaseDifference>> {
    let meas = r.column(col)?;
    PHASES
        .iter()
        .map(|&(phase, _, a, b)| {
            let d: Vec<f64> = r
                .percent
                .iter()
                .zip(meas)
                .filter(|(p, _)| **p >= a && **p < b)
                .map(|(&p, m)| interp(pct, y, p) - m)
                .collect();
            let n = d.len() as f64;
            (!d.is_empty()).then(|| PhaseDifference {
                phase,
                mean_difference: d.iter().sum::<f64>() / n,
                rms_difference: (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
                samples: d.len(),
            })
        })
        .collect()
}

/// A CSV field: quoted (inner quotes doubled) if it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// One result directory, read for comparison.
#[derive(Clone, Debug)]
pub struct ComparedRun {
    /// Its label (the directory name unless given).
    pub label: String,
    /// The directory.
    pub dir: PathBuf,
    /// Cycle percent of each row of the first cycle (0 % = right heel strike).
    pub percent: Vec<f64>,
    /// The [`CURVES`] in order, one value per row.
    pub curves: Vec<Vec<f64>>,
    /// Agreement with Winter per curve name (`hip_flexion`, ..., `grf_fore_aft`).
    pub winter: BTreeMap<String, Agreement>,
    /// Difference from Winter per curve name and phase ([`PHASES`]).
    pub phases: BTreeMap<String, Vec<PhaseDifference>>,
    /// Largest knee flexion in [`STANCE_KNEE_WINDOW`]: (deg, % of the cycle).
    pub stance_knee_peak: (f64, f64),
    /// Largest vertical GRF of the right foot in [`LOADING_WINDOW`]: (BW, %).
    pub loading_peak: (f64, f64),
    /// From summary.json where it records them: status, speed (m/s), gravity (m/s^2), heel
    /// rise (% of the cycle).
    pub status: Option<String>,
    /// Speed (m/s).
    pub speed_m_s: Option<f64>,
    /// Gravity (m/s^2).
    pub gravity_m_s2: Option<f64>,
    /// Heel rise (% of the cycle, `results::heel_rise_percent`).
    pub heel_rise_percent: Option<f64>,
    /// The EMG timing score (`results::emg_timing_score`) of summary.json's `emg_timing`.
    pub emg_timing_score: Option<f64>,
}

/// Reads `dir`'s trajectory.csv (the first cycle: the rows up to where `cycle_percent` stops
/// rising or passes 100) and summary.json if there is one. Errors name the file, row and
/// column; a summary.json that is not JSON is an error, one without a field leaves it `None`.
pub fn read_run(dir: &Path, label: Option<&str>) -> Result<ComparedRun, Error> {
    let path = dir.join("trajectory.csv");
    let csv = NamedCsv::read(&path, false)?;
    let col = |name: &str| {
        csv.column(name)
            .ok_or_else(|| csv.error(None, Some(name), "missing column".into()))
    };
    let pc = col("cycle_percent")?;
    let cols = CURVES
        .iter()
        .map(|c| col(c.0))
        .collect::<Result<Vec<_>, _>>()?;
    let mut percent = Vec::new();
    let mut curves = vec![Vec::new(); CURVES.len()];
    for r in 0..csv.len() {
        let row = csv.row(r)?;
        let p = row.value(pc)?;
        if percent.last().is_some_and(|&last| p <= last) || p > 100.0 + 1e-9 {
            break;
        }
        if p < 0.0 {
            return Err(csv.error(
                Some(row.number()),
                Some("cycle_percent"),
                format!("{p} is negative"),
            ));
        }
        percent.push(p);
        for (k, &c) in cols.iter().enumerate() {
            curves[k].push(row.value(c)?);
        }
    }
    if percent.len() < 3 {
        return Err(csv.error(
            None,
            Some("cycle_percent"),
            format!(
                "{} rows of a rising cycle percent: at least 3 are needed",
                percent.len()
            ),
        ));
    }
    let reference = Reference::winter();
    let mut winter = BTreeMap::new();
    let mut phases = BTreeMap::new();
    for (k, &(_, wcol, name, unit)) in CURVES.iter().enumerate() {
        let col = format!("{wcol}_mean");
        if let Some(a) = reference_agreement(&reference, &col, &percent, &curves[k], unit) {
            winter.insert(name.to_string(), a);
        }
        if let Some(d) = phase_differences(&reference, &col, &percent, &curves[k]) {
            phases.insert(name.to_string(), d);
        }
    }
    let peak = |y: &[f64], (a, b): (f64, f64)| {
        percent
            .iter()
            .zip(y)
            .filter(|(p, _)| **p >= a && **p <= b)
            .fold((f64::NEG_INFINITY, f64::NAN), |m, (&p, &v)| {
                if v > m.0 {
                    (v, p)
                } else {
                    m
                }
            })
    };
    let stance_knee_peak = peak(&curves[1], STANCE_KNEE_WINDOW);
    let loading_peak = peak(&curves[3], LOADING_WINDOW);
    let summary_path = dir.join("summary.json");
    let summary: Option<serde_json::Value> =
        match std::fs::read_to_string(&summary_path) {
            Ok(text) => Some(serde_json::from_str(&text).map_err(|e| {
                Error::data(&summary_path, None, None, format!("not valid JSON: {e}"))
            })?),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(Error::io("read", &summary_path)(e)),
        };
    let field = |k: &str| summary.as_ref().map(|s| &s[k]);
    let label = label.map(String::from).unwrap_or_else(|| {
        dir.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| dir.display().to_string())
    });
    Ok(ComparedRun {
        label,
        dir: dir.to_path_buf(),
        percent,
        curves,
        winter,
        phases,
        stance_knee_peak,
        loading_peak,
        status: field("status").and_then(|v| v.as_str()).map(String::from),
        speed_m_s: field("speed_m_s").and_then(|v| v.as_f64()),
        gravity_m_s2: field("gravity_m_s2").and_then(|v| v.as_f64()),
        heel_rise_percent: field("heel_rise_percent").and_then(|v| v.as_f64()),
        emg_timing_score: field("emg_timing")
            .and_then(|v| v.as_object())
            .and_then(|m| {
                let t: Vec<EmgTiming> = m
                    .values()
                    .filter_map(|e| EmgTiming::deserialize(e).ok())
                    .collect();
                emg_timing_score(&t)
            }),
    })
}

/// Reads every directory; `labels` empty (the directory names) or one per directory.
pub fn read_runs(dirs: &[PathBuf], labels: &[String]) -> Result<Vec<ComparedRun>, Error> {
    if dirs.is_empty() {
        return Err(Error::invalid(
            "dirs",
            "none",
            "name at least one result directory",
        ));
    }
    if !labels.is_empty() && labels.len() != dirs.len() {
        return Err(Error::invalid(
            "label",
            format!("{} labels", labels.len()),
            &format!("give one per directory ({}) or none", dirs.len()),
        ));
    }
    dirs.iter()
        .enumerate()
        .map(|(k, d)| read_run(d, labels.get(k).map(String::as_str)))
        .collect()
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.digits$}"))
}

/// The comparison as CSV: one row per run (label, directory, status, speed, gravity, `r` and
/// RMS per curve against Winter, the stance-knee and loading peaks with their cycle percents,
/// the heel rise). Labels and directories with commas or quotes are quoted.
pub fn comparison_csv(runs: &[ComparedRun]) -> String {
    let mut head = vec![
        "label".to_string(),
        "dir".into(),
        "status".into(),
        "speed_m_s".into(),
        "gravity_m_s2".into(),
    ];
    for &(_, _, name, unit) in &CURVES {
        head.push(format!("{name}_r"));
        head.push(format!("{name}_rms_{}", unit.to_lowercase()));
    }
    head.extend(
        [
            "stance_knee_peak_deg",
            "stance_knee_peak_percent",
            "loading_peak_bw",
            "loading_peak_percent",
            "heel_rise_percent",
            "emg_timing_score",
        ]
        .map(String::from),
    );
    let mut s = head.join(",") + "\n";
    for r in runs {
        let mut row = vec![
            csv_field(&r.label),
            csv_field(&r.dir.display().to_string()),
            csv_field(r.status.as_deref().unwrap_or("")),
            opt(r.speed_m_s, 3),
            opt(r.gravity_m_s2, 3),
        ];
        for &(_, _, name, _) in &CURVES {
            let a = &r.winter[name];
            row.push(format!("{:.4}", a.correlation));
            row.push(format!("{:.4}", a.rms_difference));
        }
        row.push(format!("{:.2}", r.stance_knee_peak.0));
        row.push(format!("{:.1}", r.stance_knee_peak.1));
        row.push(format!("{:.3}", r.loading_peak.0));
        row.push(format!("{:.1}", r.loading_peak.1));
        row.push(opt(r.heel_rise_percent, 1));
        row.push(opt(r.emg_timing_score, 3));
        s += &(row.join(",") + "\n");
    }
    s
}

/// The comparison as a text table (what `gaitpred compare` prints).
pub fn comparison_text(runs: &[ComparedRun]) -> String {
    let w = runs.iter().map(|r| r.label.len()).max().unwrap_or(5).max(5);
    let mut s = format!(
        "{:w$}  {:>11} {:>11} {:>11} {:>11} {:>11}  {:>16} {:>16} {:>10} {:>6}\n",
        "run",
        "hip r/RMS",
        "knee r/RMS",
        "ankle r/RMS",
        "vGRF r/RMS",
        "apGRF r/RMS",
        "stance knee",
        "loading peak",
        "heel rise",
        "EMG"
    );
    for r in runs {
        let cell = |name: &str, d: usize| {
            let a = &r.winter[name];
            format!("{:.2}/{:.d$}", a.correlation, a.rms_difference)
        };
        s += &format!(
            "{:w$}  {:>11} {:>11} {:>11} {:>11} {:>11}  {:>16} {:>16} {:>10} {:>6}\n",
            r.label,
            cell("hip_flexion", 1),
            cell("knee_flexion", 1),
            cell("ankle_dorsiflexion", 1),
            cell("grf_vertical", 2),
            cell("grf_fore_aft", 2),
            format!(
                "{:.1} deg at {:.0} %",
                r.stance_knee_peak.0, r.stance_knee_peak.1
            ),
            format!("{:.2} BW at {:.0} %", r.loading_peak.0, r.loading_peak.1),
            r.heel_rise_percent
                .map_or("-".to_string(), |h| format!("{h:.0} %")),
            r.emg_timing_score
                .map_or("-".to_string(), |e| format!("{e:.2}")),
        );
    }
    s += "r / RMS against Winter's normal cadence (deg, BW; right side); stance knee: peak \
          flexion in 0-25 % (Winter 21.7 deg at 14 %); loading peak: vertical GRF in 0-30 % \
          (Winter 1.10 BW at 14 %); heel rise: Perry 31 %; EMG: the activations' timing score \
          against Perry's EMG-on periods (0 none, 1 all in the periods)\n";
    s
}

/// The phase differences as CSV, one row per run, curve and phase: label, curve, phase, its
/// start and end (% of the cycle), mean and RMS difference from Winter (in the curve's unit),
/// samples.
pub fn phases_csv(runs: &[ComparedRun]) -> String {
    let mut s = String::from(
        "label,curve,unit,phase,start_percent,end_percent,mean_difference,rms_difference,samples\n",
    );
    for r in runs {
        let label = csv_field(&r.label);
        for &(_, _, name, unit) in &CURVES {
            let Some(phases) = r.phases.get(name) else {
                continue;
            };
            for (d, &(_, _, a, b)) in phases.iter().zip(&PHASES) {
                s += &format!(
                    "{label},{name},{unit},{},{a},{b},{:.4},{:.4},{}\n",
                    d.phase, d.mean_difference, d.rms_difference, d.samples
                );
            }
        }
    }
    s
}

/// The phase differences as a text table (`gaitpred compare --phases`): per run and curve,
/// mean / RMS difference from Winter in each of Perry's phases.
pub fn phases_text(runs: &[ComparedRun]) -> String {
    let w = runs.iter().map(|r| r.label.len()).max().unwrap_or(5).max(5);
    let mut s = format!("{:w$}  {:<24}", "run", "curve (unit)");
    for &(_, abbr, a, b) in &PHASES {
        s += &format!(" {:>12}", format!("{abbr} {a:.0}-{b:.0}"));
    }
    s += "\n";
    for r in runs {
        for &(_, _, name, unit) in &CURVES {
            let d = if unit == "BW" { 2 } else { 1 };
            let Some(phases) = r.phases.get(name) else {
                continue;
            };
            s += &format!("{:w$}  {:<24}", r.label, format!("{name} ({unit})"));
            for p in phases {
                s += &format!(
                    " {:>12}",
                    format!("{:+.d$}/{:.d$}", p.mean_difference, p.rms_difference)
                );
            }
            s += "\n";
        }
    }
    s += "mean / RMS of run minus Winter's mean in Perry's phases (% of the cycle, start \
          included, end excluded: loading response, mid-stance, terminal stance, pre-swing, \
          initial, mid- and terminal swing); + where the run's curve is above Winter's (more \
          flexion, dorsiflexion, vertical force, forward force)\n";
    s
}
