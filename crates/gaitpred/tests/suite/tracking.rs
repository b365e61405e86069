//! Tracking Winter's joint angles with the muscle-driven model (issue 15): the solution follows
//! the data, is physically consistent, reports Eq. 35 alone, and warm-starts a prediction.

use gaitpred::model::paper_model;
use gaitpred::predict::{solve_half_cycle, PredictOptions, Tracking, DEFAULT_TRACK_WEIGHT};
use gaitpred::results::{derive, full_cycle, load_guess, winter_agreement, write_outputs};
use gaitpred::Error;
use musculo_core::Muscle;

#[test]
fn tracking_winter_follows_the_data_and_warm_starts_a_prediction() {
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let model = paper_model(g).unwrap();
    let opts = PredictOptions {
        gravity_m_s2: g,
        speed_m_s: 1.325, // Winter's
        tracking: Some(Tracking::winter(DEFAULT_TRACK_WEIGHT)),
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    assert_eq!(half.solution.status, collocation::SolveStatus::Converged);
    let c = full_cycle(&model, &half).unwrap();
    let d = derive(&model, &c);
    let wa = winter_agreement(&c, &d);
    for a in ["hip_flexion", "knee_flexion", "ankle_dorsiflexion"] {
        let rms = wa[a].rms_difference;
        eprintln!("{a}: RMS {rms:.2} deg, r = {:.3}", wa[a].correlation);
        assert!(rms < 3.0, "{a}: RMS {rms} deg against Winter");
    }
    // the ground forces are tracked too (Winter's data has them): closer than the 0.10 BW of
    // tracking the angles alone
    let grf = wa["grf_vertical"].rms_difference;
    eprintln!("vertical GRF: RMS {grf:.3} BW");
    assert!(grf < 0.08, "vertical GRF RMS {grf} BW");
    // Newton's third law over the cycle: the mean vertical ground force is one body weight
    let n = c.states.len() - 1;
    let mean_bw = (1..=n)
        .map(|k| (d.grf_n[0][k][1] + d.grf_n[1][k][1]) / d.body_weight_n)
        .sum::<f64>()
        / n as f64;
    assert!(
        (mean_bw - 1.0).abs() < 0.02,
        "mean vertical force {mean_bw} BW"
    );
    // the reported objective is Eq. 35 alone (recomputed from the activations), not the sum
    let w: Vec<f64> = (0..16)
        .map(|i| model.muscle(i).muscle.volume_weight())
        .collect();
    let total: f64 = w.iter().sum();
    let act = model.layout().act();
    let sol = &half.solution;
    let m = sol.states.len() - 1;
    let eq35 = (1..=m)
        .map(|k| {
            (0..16)
                .map(|i| w[i] / total * sol.states[k][act + i].powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / m as f64;
    assert!(
        (sol.objective - eq35).abs() < 1e-12 * eq35.max(1.0),
        "{} vs {eq35}",
        sol.objective
    );
    // a prediction (no tracking) started from it converges
    let dir = std::env::temp_dir().join(format!("gaitpred-track-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_outputs(&model, &half, &dir, None).unwrap();
    // a result's own trajectory.csv is a valid measured file: its angles read back
    let back = Tracking::from_csv(&dir.join("trajectory.csv"), 1.0, false).unwrap();
    let l = model.layout();
    let (legs, k) = (&l.legs, c.states.len() / 3);
    let want = [
        legs[0].hip,
        legs[0].knee,
        legs[0].ankle,
        legs[1].hip,
        legs[1].knee,
        legs[1].ankle,
    ]
    .map(|j| c.states[k][j]);
    // ... and its ground forces (trajectory.csv has them in body weights)
    let g = back.grf_bw.as_ref().expect("ground forces read");
    let want_v = d.grf_n[0][k][1] / d.body_weight_n;
    assert!((g[k][0] - want_v).abs() < 1e-8, "{} vs {want_v}", g[k][0]);
    let got = back.angles_rad[k];
    for j in 0..6 {
        assert!(
            (got[j] - want[j]).abs() < 1e-9,
            "angle {j}: {} vs {}",
            got[j],
            want[j]
        );
    }
    let guess = load_guess(&model, &dir.join("trajectory.csv"), opts.symmetry).unwrap();
    let predict = PredictOptions {
        tracking: None,
        coarse_nodes: 0,
        ..opts.clone()
    };
    let p = solve_half_cycle(&model, &predict, Some(guess), &mut collocation::NoObserver).unwrap();
    assert_eq!(p.solution.status, collocation::SolveStatus::Converged);
    eprintln!(
        "prediction from the tracking solution: {} iterations, J = {:.6}",
        p.solution.nlp.iterations, p.solution.objective
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn scratch_file(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("gaitpred-trackcsv-{}-{name}", std::process::id()))
}

/// Writes a scratch file; [`clean`] removes it at the end of the test.
fn write(name: &str, text: &str) -> std::path::PathBuf {
    let p = scratch_file(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn clean(names: &[&str]) {
    for name in names {
        let _ = std::fs::remove_file(scratch_file(name));
    }
}

/// The measured-data reader: percent or time, both sides or one side mirrored on request,
/// named errors for missing columns, bad numbers and a cycle that does not increase.
#[test]
fn measured_joint_angle_files_are_read_or_named_errors() {
    let head = "gait_cycle_percent,hip_flexion_r_deg,knee_flexion_r_deg,ankle_dorsiflexion_r_deg";
    let both = format!("{head},hip_flexion_l_deg,knee_flexion_l_deg,ankle_dorsiflexion_l_deg");
    let mut text = format!("# a comment\n{both}\n");
    for k in 0..=10 {
        let p = 10.0 * k as f64;
        text += &format!(
            "{p},{},{},{},{},{},{}\n",
            p,
            2.0 * p,
            -p,
            p + 1.0,
            p + 2.0,
            p + 3.0
        );
    }
    let t = Tracking::from_csv(&write("both.csv", &text), 2.0, false).unwrap();
    assert_eq!(t.percent.len(), 11);
    assert!((t.angles_rad[3][1] - 60f64.to_radians()).abs() < 1e-15);
    assert!((t.angles_rad[3][5] - 33f64.to_radians()).abs() < 1e-15);
    // one side: an error without --mirror, the right side half a cycle later with it
    let mut right = format!("{head}\n");
    for k in 0..=10 {
        let p = 10.0 * k as f64;
        right += &format!("{p},{},{},{}\n", p, 2.0 * p, -p);
    }
    let p = write("right.csv", &right);
    match Tracking::from_csv(&p, 2.0, false).unwrap_err() {
        Error::Data { column, reason, .. } => {
            assert_eq!(column.as_deref(), Some("hip_flexion_l_deg"));
            assert!(reason.contains("--mirror"), "{reason}");
        }
        e => panic!("{e}"),
    }
    let m = Tracking::from_csv(&p, 2.0, true).unwrap();
    // left hip at 20 % = right hip at 70 % = 70 deg
    assert!((m.angles_rad[2][3] - 70f64.to_radians()).abs() < 1e-12);
    // time instead of percent: 0..2 s is 0..100 %
    let timed = right
        .replacen("gait_cycle_percent", "time_s", 1)
        .replace(&format!("\n{},", 100.0), "\n100,");
    let lines: Vec<String> = timed
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                l.to_string()
            } else {
                let mut c: Vec<String> = l.split(',').map(String::from).collect();
                c[0] = format!("{}", 0.2 * (i - 1) as f64);
                c.join(",")
            }
        })
        .collect();
    let tt = Tracking::from_csv(&write("timed.csv", &lines.join("\n")), 2.0, true).unwrap();
    assert!((tt.percent[5] - 50.0).abs() < 1e-9, "{:?}", tt.percent);
    // bad number, cycle not increasing, no cycle column
    let bad = text.replacen("30,30,60", "30,abc,60", 1);
    match Tracking::from_csv(&write("bad.csv", &bad), 2.0, false).unwrap_err() {
        Error::Data { row, column, .. } => {
            assert_eq!(column.as_deref(), Some("hip_flexion_r_deg"));
            assert_eq!(row, Some(4)); // the fourth data row (30 %)
        }
        e => panic!("{e}"),
    }
    let back = text.replacen("\n30,", "\n5,", 1);
    let e = Tracking::from_csv(&write("back.csv", &back), 2.0, false).unwrap_err();
    assert!(e.to_string().contains("does not increase"), "{e}");
    let none = text.replacen("gait_cycle_percent", "phase", 1);
    let e = Tracking::from_csv(&write("none.csv", &none), 2.0, false).unwrap_err();
    assert!(e.to_string().contains("gait_cycle_percent"), "{e}");
    assert!(t.grf_bw.is_none());
    // ground forces: all four columns or none
    let partial = text.replacen(
        "ankle_dorsiflexion_l_deg",
        "ankle_dorsiflexion_l_deg,grf_vertical_r_bw",
        1,
    );
    let partial: String = partial
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i >= 2 {
                format!("{l},1.0\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    match Tracking::from_csv(&write("partial.csv", &partial), 2.0, false).unwrap_err() {
        Error::Data { column, .. } => assert_eq!(column.as_deref(), Some("grf_fore_aft_r_bw")),
        e => panic!("{e}"),
    }
    let e = Tracking::from_csv(&write("both.csv", &text), -1.0, false).unwrap_err();
    assert!(e.to_string().contains("track-weight"), "{e}");
    clean(&[
        "both.csv",
        "right.csv",
        "timed.csv",
        "bad.csv",
        "back.csv",
        "none.csv",
        "partial.csv",
    ]);
}

/// OpenSim storage files (degrees or radians), ground forces in newtons, and the first
/// complete cycle of a file whose cycle percent is blank outside complete cycles (as
/// `analysis.csv` writes it).
#[test]
fn storage_files_newtons_and_partial_cycles_are_read() {
    let coords = "hip_flexion_r\tknee_flexion_r\tankle_dorsiflexion_r";
    let mut mot = format!(
        "motion\nversion=1\nnRows=11\nnColumns=4\ninDegrees=yes\nendheader\ntime\t{coords}\n"
    );
    for k in 0..=10 {
        let p = 10.0 * k as f64;
        mot += &format!("{}\t{p}\t{}\t{}\n", 0.1 * k as f64, 2.0 * p, -p);
    }
    let p = write("right.mot", &mot);
    match Tracking::from_file(&p, 2.0, false, 700.0).unwrap_err() {
        Error::Data { column, .. } => assert_eq!(column.as_deref(), Some("hip_flexion_l")),
        e => panic!("{e}"),
    }
    let t = Tracking::from_file(&p, 2.0, true, 700.0).unwrap();
    assert!((t.percent[4] - 40.0).abs() < 1e-9);
    assert!((t.angles_rad[4][1] - 80f64.to_radians()).abs() < 1e-12);
    // left knee at 20 % = right knee at 70 % = 140 deg
    assert!((t.angles_rad[2][4] - 140f64.to_radians()).abs() < 1e-12);
    let rad = mot.replace("inDegrees=yes", "inDegrees=no");
    let tr = Tracking::from_file(&write("rad.mot", &rad), 2.0, true, 700.0).unwrap();
    assert!((tr.angles_rad[4][1] - 80.0).abs() < 1e-12);

    // CSV with forces in N, a blank percent before and after one complete cycle, then a
    // second cycle that must not be read
    let head = "cycle_percent,hip_flexion_r_deg,knee_flexion_r_deg,ankle_dorsiflexion_r_deg,\
        grf_vertical_r_n,grf_fore_aft_r_n,grf_vertical_l_n,grf_fore_aft_l_n";
    let mut csv = format!("{head}\n,1,1,1,0,0,0,0\n");
    for cycle in 0..2 {
        for k in 0..=10 {
            let p = 10.0 * k as f64;
            let a = if cycle == 0 { p } else { 999.0 };
            csv += &format!("{p},{a},{a},{a},{},70,0,0\n", 7.0 * p);
        }
    }
    csv += ",1,1,1,0,0,0,0\n";
    let p = write("newton.csv", &csv);
    let e = Tracking::from_csv(&p, 2.0, true).unwrap_err();
    assert!(e.to_string().contains("body weight"), "{e}");
    let t = Tracking::from_file(&p, 2.0, true, 700.0).unwrap();
    assert_eq!(t.percent.len(), 11, "{:?}", t.percent);
    assert!(t.angles_rad.iter().all(|a| a[0] < 2.0), "second cycle read");
    let g = t.grf_bw.as_ref().unwrap();
    // 7 * 50 N at 50 % over 700 N = 0.5 BW; fore-aft 70 N = 0.1 BW
    assert!((g[5][0] - 0.5).abs() < 1e-12 && (g[5][1] - 0.1).abs() < 1e-12);
    clean(&["right.mot", "rad.mot", "newton.csv"]);
}
