//! `gaitpred::compare` on hand-made result directories with known answers: Winter's own curves
//! agree with Winter perfectly and have Winter's published peaks; a shifted copy keeps r = 1 at
//! an RMS of the shift; bad files are named.

use gaitpred::compare::{comparison_csv, phases_csv, phases_text, read_run, read_runs, PHASES};
use gaitpred::results::Reference;
use std::path::PathBuf;

fn scratch_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("gaitpred-compare-{name}-{}", std::process::id()))
}

/// A fresh, empty directory for one test; [`clean`] removes it at the end.
fn scratch(name: &str) -> PathBuf {
    let d = scratch_path(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn clean(names: &[&str]) {
    for name in names {
        let _ = std::fs::remove_dir_all(scratch_path(name));
    }
}

/// A trajectory.csv of Winter's mean curves (plus `shift` on the hip), with an unrelated column
/// first and, after the cycle, the rows of a second one that must be ignored.
fn winter_run(dir: &std::path::Path, shift_deg: f64) {
    winter_run_with(dir, shift_deg, |_| 0.0, |_| 0.0);
}

/// [`winter_run`] with `ankle_shift(percent)` and `knee_shift(percent)` (deg) added.
fn winter_run_with(
    dir: &std::path::Path,
    shift_deg: f64,
    ankle_shift: impl Fn(f64) -> f64,
    knee_shift: impl Fn(f64) -> f64,
) {
    let r = Reference::winter();
    let col = |n: &str| r.column(n).unwrap();
    let mut s = String::from(
        "time_s,cycle_percent,hip_flexion_r_deg,knee_flexion_r_deg,ankle_dorsiflexion_r_deg,\
         grf_vertical_r_bw,grf_fore_aft_r_bw\n",
    );
    for cycle in 0..2 {
        for (k, &p) in r.percent.iter().enumerate() {
            let junk = if cycle == 0 { 0.0 } else { 1e3 };
            s += &format!(
                "{},{p},{},{},{},{},{}\n",
                p / 100.0,
                col("hip_flexion_deg_mean")[k] + shift_deg + junk,
                col("knee_flexion_deg_mean")[k] + knee_shift(p) + junk,
                col("ankle_dorsiflexion_deg_mean")[k] + ankle_shift(p),
                col("grf_vertical_BW_mean")[k],
                col("grf_fore_aft_BW_mean")[k],
            );
        }
    }
    std::fs::write(dir.join("trajectory.csv"), s).unwrap();
}

#[test]
fn winter_compared_with_itself_agrees_and_has_its_published_peaks() {
    let dir = scratch("self");
    winter_run(&dir, 0.0);
    // No summary.json: the fields it would give are absent, not invented.
    let run = read_run(&dir, None).unwrap();
    assert_eq!(
        run.percent.len(),
        Reference::winter().percent.len(),
        "one cycle"
    );
    for (name, a) in &run.winter {
        assert!(
            (a.correlation - 1.0).abs() < 1e-12,
            "{name}: r {}",
            a.correlation
        );
        assert!(a.rms_difference < 1e-12, "{name}: RMS {}", a.rms_difference);
    }
    assert_eq!(run.winter.len(), 5);
    // Winter (2009): stance knee 21.7 deg at 14 %, loading peak 1.10 BW at 14 %.
    assert!((run.stance_knee_peak.0 - 21.7).abs() < 0.05 && run.stance_knee_peak.1 == 14.0);
    assert!((run.loading_peak.0 - 1.10).abs() < 0.005 && run.loading_peak.1 == 14.0);
    assert_eq!(run.status, None);
    assert_eq!(run.heel_rise_percent, None);

    // A hip 5 deg higher: the same shape (r = 1), RMS 5 deg; the others unchanged.
    let shifted = scratch("shifted");
    winter_run(&shifted, 5.0);
    std::fs::write(
        shifted.join("summary.json"),
        r#"{"status": "converged", "speed_m_s": 1.3, "gravity_m_s2": 9.81, "heel_rise_percent": 31.0,
            "emg_timing": {
              "a": {"activation_share_in_periods": 1.0, "periods_share_of_cycle": 0.5},
              "b": {"activation_share_in_periods": 0.5, "periods_share_of_cycle": 0.5},
              "c": {"activation_share_in_periods": 0.2, "periods_share_of_cycle": 1.0}}}"#,
    )
    .unwrap();
    let runs = read_runs(
        &[dir.clone(), shifted.clone()],
        &["a".into(), "b, shifted".into()],
    )
    .unwrap();
    let hip = &runs[1].winter["hip_flexion"];
    assert!((hip.correlation - 1.0).abs() < 1e-12);
    assert!((hip.rms_difference - 5.0).abs() < 1e-9);
    assert!(runs[1].winter["knee_flexion"].rms_difference < 1e-12);
    assert_eq!(runs[1].status.as_deref(), Some("converged"));
    assert_eq!(runs[1].heel_rise_percent, Some(31.0));
    // EMG timing: a muscle active only in its periods scores 1, one at the constant's share 0,
    // one whose periods cover the cycle has no score: mean 0.5.
    assert_eq!(runs[1].emg_timing_score, Some(0.5));
    assert_eq!(runs[0].emg_timing_score, None);
    let csv = comparison_csv(&runs);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3);
    let head: Vec<&str> = lines[0].split(',').collect();
    let hip_rms = head
        .iter()
        .position(|h| *h == "hip_flexion_rms_deg")
        .unwrap();
    // The label with a comma is quoted, so the row still has the header's fields after it.
    assert!(lines[2].starts_with("\"b, shifted\","), "{}", lines[2]);
    let row: Vec<&str> = lines[2]
        .trim_start_matches("\"b, shifted\",")
        .split(',')
        .collect();
    assert_eq!(row.len() + 1, head.len());
    assert_eq!(row[hip_rms - 1], "5.0000");
    clean(&["self", "shifted"]);
}

/// The error of reading a run of Winter's curves whose `file` (empty if absent) was replaced
/// by `edit` of its text.
fn broken_run(name: &str, file: &str, edit: impl FnOnce(&str) -> String) -> String {
    let dir = scratch(name);
    winter_run(&dir, 0.0);
    let path = dir.join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    std::fs::write(&path, edit(&text)).unwrap();
    read_run(&dir, None).unwrap_err().to_string()
}

#[test]
fn bad_result_directories_are_named() {
    let none = scratch("none");
    let e = read_run(&none, None).unwrap_err().to_string();
    assert!(e.contains("trajectory.csv"), "{e}");
    // A missing column is named.
    let e = broken_run("nocol", "trajectory.csv", |t| {
        t.replace("knee_flexion_r_deg", "knee_r")
    });
    assert!(
        e.contains("knee_flexion_r_deg") && e.contains("missing column"),
        "{e}"
    );
    // A value that is not a number: file, row and column.
    let e = broken_run("nan", "trajectory.csv", |t| {
        let mut lines: Vec<String> = t.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[3].split(',').map(String::from).collect();
        cells[4] = "abc".into();
        lines[3] = cells.join(",");
        lines.join("\n")
    });
    assert!(
        e.contains("ankle_dorsiflexion_r_deg") && e.contains("abc"),
        "{e}"
    );
    // A summary.json that is not JSON.
    let e = broken_run("json", "summary.json", |_| "{ not json".into());
    assert!(e.contains("summary.json") && e.contains("JSON"), "{e}");
    let dir = scratch_path("json");
    // Labels: one per directory or none; at least one directory.
    let e = read_runs(&[dir.clone(), dir.clone()], &["only one".into()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("label") && e.contains("one per directory"),
        "{e}"
    );
    let e = read_runs(&[], &[]).unwrap_err().to_string();
    assert!(e.contains("at least one"), "{e}");
    clean(&["none", "nocol", "nan", "json"]);
}

#[test]
fn a_difference_confined_to_mid_stance_is_found_in_mid_stance_only() {
    // The ankle 6 deg more dorsiflexed from 10 to 30 % (Perry's mid-stance, end excluded) and
    // the knee 3 deg more flexed at 30 % alone (the first sample of terminal stance).
    let dir = scratch("phases");
    winter_run_with(
        &dir,
        0.0,
        |p| if (10.0..30.0).contains(&p) { 6.0 } else { 0.0 },
        |p| if p == 30.0 { 3.0 } else { 0.0 },
    );
    let run = read_run(&dir, Some("mst, ankle")).unwrap();
    // Winter's samples every 2 % from 0 to 100 (100 % is the next heel strike: not counted
    // twice): 5, 10, 10, 5, 7, 7 and 6 per phase.
    let counts = [5, 10, 10, 5, 7, 7, 6];
    let ankle = &run.phases["ankle_dorsiflexion"];
    assert_eq!(ankle.len(), PHASES.len());
    for ((d, &(phase, ..)), n) in ankle.iter().zip(&PHASES).zip(counts) {
        assert_eq!(d.phase, phase);
        assert_eq!(d.samples, n, "{phase}");
        let want = if phase == "mid_stance" { 6.0 } else { 0.0 };
        assert!((d.mean_difference - want).abs() < 1e-9, "{phase}: {d:?}");
        assert!((d.rms_difference - want).abs() < 1e-9, "{phase}: {d:?}");
    }
    let knee = &run.phases["knee_flexion"];
    for (d, &(phase, ..)) in knee.iter().zip(&PHASES) {
        // one of terminal stance's 10 samples off by 3: mean 0.3, RMS sqrt(9 / 10)
        let (mean, rms) = if phase == "terminal_stance" {
            (0.3, 0.9f64.sqrt())
        } else {
            (0.0, 0.0)
        };
        assert!((d.mean_difference - mean).abs() < 1e-9, "{phase}: {d:?}");
        assert!((d.rms_difference - rms).abs() < 1e-9, "{phase}: {d:?}");
    }
    for name in ["hip_flexion", "grf_vertical", "grf_fore_aft"] {
        assert!(
            run.phases[name].iter().all(|d| d.rms_difference < 1e-12),
            "{name}"
        );
    }
    let text = phases_text(std::slice::from_ref(&run));
    let line = text
        .lines()
        .find(|l| l.contains("ankle_dorsiflexion"))
        .unwrap();
    assert!(
        line.contains("+6.0/6.0") && line.contains("+0.0/0.0"),
        "{line}"
    );
    let csv = phases_csv(&[run]);
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 5 * PHASES.len());
    // the label with a comma is quoted
    assert!(
        rows.contains(&"\"mst, ankle\",ankle_dorsiflexion,deg,mid_stance,10,30,6.0000,6.0000,10"),
        "{csv}"
    );
    clean(&["phases"]);
}
