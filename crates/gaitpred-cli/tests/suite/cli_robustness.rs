//! Nothing lost, nothing silently wrong: output errors, result directories written whole,
//! inputs checked before the work, interrupts that keep the best iterate, provenance.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn gaitpred(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(args)
        .output()
        .expect("run gaitpred")
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gaitpred-robust-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

/// A quick 8-node prediction (`max_iter` iterations) at Earth gravity into `dir`.
fn quick_prediction(dir: &Path, max_iter: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "predict",
        "--gravity",
        "earth",
        "--nodes",
        "8",
        "--max-iter",
        max_iter,
        "--quiet",
        "--out",
    ];
    args.push(dir.to_str().unwrap());
    args.extend_from_slice(extra);
    gaitpred(&args)
}

#[test]
fn a_full_or_closed_standard_output_is_an_error_not_a_panic() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(["model", "--json"])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("standard output"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    // A closed pipe: the reader is gone before the model is printed.
    let mut child = Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(["model", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert_ne!(o.status.code(), Some(101), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn an_unusable_output_directory_is_refused_before_solving() {
    let base = scratch("out");
    std::fs::create_dir_all(&base).unwrap();
    let file = base.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let o = quick_prediction(&file, "3000", &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "no summary: nothing was solved");
    // A directory with files that are not a gaitpred result is not taken (nor emptied).
    let foreign = base.join("thesis");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("chapter1.tex"), "text").unwrap();
    let o = quick_prediction(&foreign, "3", &[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no gaitpred result"), "{}", stderr(&o));
    assert_eq!(names(&foreign), vec!["chapter1.tex".to_string()]);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn a_result_directory_holds_one_run_and_records_how_it_was_made() {
    let dir = scratch("whole");
    // An older run with figures.
    let o = quick_prediction(&dir, "3", &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(names(&dir).contains(&"grf.png".to_string()));
    // A new run without figures replaces it as a whole: no old figures beside new files.
    let o = quick_prediction(&dir, "2", &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        names(&dir).iter().map(String::as_str).collect::<Vec<_>>(),
        vec![
            "config.toml",
            "controls.sto",
            "external_loads.xml",
            "gaitpred.osim",
            "grf.mot",
            "motion.mot",
            "report.html",
            "states.sto",
            "summary.json",
            "trajectory.csv"
        ]
    );
    // No staging directory is left beside it.
    let parent = dir.parent().unwrap();
    let stem = dir.file_name().unwrap().to_string_lossy().to_string();
    assert!(!names(parent)
        .iter()
        .any(|n| n.contains(&stem) && n.contains(".partial")));
    let s = json(&dir.join("summary.json"));
    assert_eq!(s["stages"][0]["iterations"], 2);
    let p = &s["provenance"];
    assert_eq!(p["program"], "gaitpred");
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(p["guess"], "built-in");
    let cmd: Vec<&str> = p["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(cmd.windows(2).any(|w| w == ["--max-iter", "2"]), "{cmd:?}");
    assert_eq!(s["settings"]["tolerance"], 1e-6);
    assert_eq!(s["settings"]["max_iterations"], 2);
    // From the built-in guess two starts by default: the built-in guess and seed 1.
    let seeds: Vec<serde_json::Value> = p["starts"]
        .as_array()
        .expect("starts recorded")
        .iter()
        .map(|r| r["seed"].clone())
        .collect();
    assert_eq!(seeds, vec![serde_json::Value::Null, serde_json::json!(1)]);
    // From a result, one start.
    let warm = scratch("whole-warm");
    let o = quick_prediction(
        &warm,
        "2",
        &["--no-figures", "--guess", dir.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let w = json(&warm.join("summary.json"));
    assert!(
        w["provenance"]["starts"]
            .as_array()
            .is_none_or(|a| a.is_empty()),
        "{}",
        w["provenance"]
    );
    // The run's config.toml with --guess added runs too (the default start count is not
    // written into it as if it had been given).
    let again = scratch("whole-again");
    let config = dir.join("config.toml");
    let o = gaitpred(&[
        "predict",
        "--config",
        config.to_str().unwrap(),
        "--guess",
        dir.to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&warm);
    let _ = std::fs::remove_dir_all(&again);
}

#[test]
fn inconsistent_or_partial_inputs_are_refused() {
    let dir = scratch("inputs");
    let pred = dir.join("pred");
    let o = quick_prediction(&pred, "3", &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let p = pred.to_str().unwrap();
    let sim = dir.join("sim");
    let s = sim.to_str().unwrap();
    for (args, word) in [
        // gains without feedback would be ignored
        (
            vec!["simulate", p, "--kp", "1000", "--out", s],
            "--closed-loop",
        ),
        // PD gains with the default LQR would be ignored
        (
            vec!["simulate", p, "--closed-loop", "--kp", "3", "--out", s],
            "--controller pd",
        ),
        // a push that is not a number, or before the start
        (
            vec!["simulate", p, "--push", "NaN", "0.5", "--out", s],
            "push impulse",
        ),
        (
            vec!["simulate", p, "--push", "10", "-1", "--out", s],
            "push time",
        ),
        // a ground step without a ramp length is fine, with NaN height it is not
        (
            vec!["simulate", p, "--ground-step", "NaN", "1", "--out", s],
            "height_m",
        ),
        // a gravity other than the prediction's
        (vec!["simulate", p, "--gravity", "moon", "--out", s], "9.81"),
        // negative numbers without '=' get the same message as with it
        (vec!["predict", "--nodes", "-5"], "--nodes"),
        (
            vec!["simulate", p, "--strides", "-2", "--out", s],
            "--strides",
        ),
        // an output of gigabytes (a row per step) needs --force
        (
            vec![
                "simulate",
                p,
                "--strides",
                "1000",
                "--step",
                "0.0001",
                "--out",
                s,
            ],
            "--force",
        ),
        // a coarse start finer than the requested mesh
        (
            vec!["predict", "--coarse-nodes", "200", "--nodes", "24"],
            "coarse_nodes",
        ),
    ] {
        let o = gaitpred(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(word), "{args:?}: {}", stderr(&o));
    }
    assert!(!sim.exists(), "nothing simulated");
    // A trajectory without the summary.json that records its gravity.
    let lonely = dir.join("lonely");
    std::fs::create_dir_all(&lonely).unwrap();
    std::fs::copy(pred.join("trajectory.csv"), lonely.join("trajectory.csv")).unwrap();
    let o = gaitpred(&["simulate", lonely.to_str().unwrap(), "--out", s]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--gravity"), "{}", stderr(&o));
    // A partial cycle as a guess: the first 5 of 9 rows.
    let text = std::fs::read_to_string(pred.join("trajectory.csv")).unwrap();
    let part: Vec<&str> = text.lines().take(1 + 5).collect();
    let partial = dir.join("partial.csv");
    std::fs::write(&partial, part.join("\n")).unwrap();
    let o = gaitpred(&[
        "predict",
        "--gravity",
        "earth",
        "--nodes",
        "8",
        "--guess",
        partial.to_str().unwrap(),
        "--out",
        dir.join("p2").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not one full gait cycle"),
        "{}",
        stderr(&o)
    );
    // Simulated open loop, the summary records what was used: gravity, input, no gains.
    let o = gaitpred(&["simulate", p, "--out", s, "--no-figures", "--quiet"]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}",
        stderr(&o)
    );
    let sj = json(&sim.join("summary.json"));
    assert_eq!(sj["gravity_m_s2"], 9.81);
    assert!(sj["gains"].is_null());
    assert!(sj["input"].as_str().unwrap().ends_with("trajectory.csv"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_interrupt_writes_the_best_iterate_with_status_interrupted() {
    let dir = scratch("sigint");
    let mut child = Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args([
            "predict",
            "--gravity",
            "earth",
            "--nodes",
            "40",
            "--no-figures",
            "--out",
            dir.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the solver prints its first iteration lines, then send SIGINT.
    let err = child.stderr.take().unwrap();
    let mut lines = BufReader::new(err).lines();
    let mut seen = Vec::new();
    for line in lines.by_ref() {
        let line = line.unwrap();
        let started = line.trim_start().starts_with("10 ");
        seen.push(line);
        if started {
            break;
        }
    }
    let pid = child.id() as i32;
    // SAFETY: kill(2) on our own child process.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen:?} {rest:?}");
    let s = json(&dir.join("summary.json"));
    assert_eq!(s["status"], "interrupted", "{rest:?}");
    let rows = std::fs::read_to_string(dir.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count();
    assert!(rows > 10, "{rows} rows");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_coarse_integration_step_never_reports_not_a_number_as_success() {
    let dir = scratch("step");
    let pred = dir.join("pred");
    let o = quick_prediction(&pred, "3", &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    for step in ["0.02", "0.05"] {
        let sim = dir.join(format!("sim{step}"));
        let o = gaitpred(&[
            "simulate",
            pred.to_str().unwrap(),
            "--step",
            step,
            "--strides",
            "2",
            "--quiet",
            "--out",
            sim.to_str().unwrap(),
        ]);
        let s = json(&sim.join("summary.json"));
        let outcome = s["outcome"].as_str().unwrap();
        let want = if outcome == "integration_failure" {
            2
        } else {
            0
        };
        assert_eq!(
            o.status.code(),
            Some(want),
            "{step}: {outcome} {}",
            stderr(&o)
        );
        assert!(
            s["max_residual"].as_f64().is_some_and(f64::is_finite),
            "{s}"
        );
        for d in s["deviation"].as_array().unwrap() {
            assert!(
                d["max_joint_rms_deg"].as_f64().is_some_and(f64::is_finite),
                "{d}"
            );
        }
        let csv = std::fs::read_to_string(sim.join("trajectory.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        for line in csv.lines().skip(1) {
            for (cell, name) in line.split(',').zip(&header) {
                let v: f64 = cell.parse().unwrap();
                // the centre of pressure of an unloaded foot is undefined (NaN) by definition
                assert!(
                    v.is_finite() || name.starts_with("cop_x_"),
                    "{step}: {name} {line}"
                );
            }
        }
        assert!(!names(&sim).iter().any(|n| n.contains(".partial")));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `gaitpred analyze` on a result directory: one analysis row per motion row, the columns it
/// documents, a summary with the root residuals and reserves; bad input named.
#[test]
fn analyze_writes_one_row_per_frame_and_names_bad_input() {
    let dir = scratch("analyze");
    let pred = dir.join("pred");
    let o = quick_prediction(&pred, "3", &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let out = dir.join("an");
    let o = gaitpred(&[
        "analyze",
        pred.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}",
        stderr(&o)
    );
    assert!(out.join("analysis.svg").is_file() && out.join("analysis.png").is_file());
    let text = std::fs::read_to_string(out.join("analysis.csv")).unwrap();
    let motion = std::fs::read_to_string(pred.join("motion.mot")).unwrap();
    let motion_rows = motion.lines().skip_while(|l| *l != "endheader").count() - 2;
    assert_eq!(text.lines().count() - 1, motion_rows);
    let head = text.lines().next().unwrap();
    for c in [
        "time_s",
        "cycle_percent",
        "hip_y_m",
        "knee_flexion_r_speed_rad_s",
        "knee_flexion_l_deg",
        "grf_vertical_r_bw",
        "residual_hip_x_n",
        "muscle_moment_knee_flexion_r_nm",
        "joint_moment_ankle_dorsiflexion_l_nm",
        "activation_vasti_r_frac",
        "force_soleus_l_n",
        "reserve_moment_hip_flexion_r_nm",
    ] {
        assert!(head.split(',').any(|h| h == c), "no column {c}");
    }
    let sj = json(&out.join("summary.json"));
    assert_eq!(sj["frames"].as_u64().unwrap() as usize, motion_rows);
    assert!(sj["root_residual_rms"]["hip_y"].is_number());
    assert!(sj["grf"].as_str().unwrap().ends_with("grf.mot"));
    // the angle columns are the motion's own (motion.mot is in degrees)
    let col =
        |head: &str, sep: char, name: &str| head.split(sep).position(|h| h.trim() == name).unwrap();
    let mut mot = motion.lines().skip_while(|l| *l != "endheader").skip(1);
    let mot_head = mot.next().unwrap();
    let (kc, ac) = (
        col(mot_head, '\t', "knee_flexion_r"),
        col(head, ',', "knee_flexion_r_deg"),
    );
    for (m_row, a_row) in mot.zip(text.lines().skip(1)) {
        let m: f64 = m_row.split('\t').nth(kc).unwrap().trim().parse().unwrap();
        let a: f64 = a_row.split(',').nth(ac).unwrap().parse().unwrap();
        assert!((m - a).abs() < 1e-6 * (1.0 + m.abs()), "{m} vs {a}");
    }
    for (args, word) in [
        (vec!["analyze", "/nonexistent/dir"], "/nonexistent/dir"),
        (
            vec![
                "analyze",
                pred.to_str().unwrap(),
                "--reserve-weight",
                "-1",
                "--out",
                dir.join("an2").to_str().unwrap(),
            ],
            "reserve-weight",
        ),
    ] {
        let o = gaitpred(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(word), "{args:?}: {}", stderr(&o));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `gaitpred track` is the prediction problem with the data tracked: Winter's data at its own
/// speed by default; a file (here a result's own motion.mot) needs --speed, and tracking a
/// result's own motion from that result as guess converges at once.
#[test]
fn track_solves_the_tracking_problem_and_asks_for_a_files_speed() {
    let dir = scratch("track");
    let a = dir.join("winter");
    let o = gaitpred(&[
        "track",
        "winter",
        "--nodes",
        "24",
        "--no-figures",
        "--quiet",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sj = json(&a.join("summary.json"));
    assert_eq!(sj["speed_m_s"].as_f64(), Some(1.325));
    assert_eq!(sj["gravity_m_s2"].as_f64(), Some(9.81));
    assert_eq!(sj["settings"]["tracking"]["weight"].as_f64(), Some(15.0));
    assert!(sj["settings"]["tracking"]["source"]
        .as_str()
        .unwrap()
        .starts_with("Winter"));
    let mot = a.join("motion.mot");
    let b = dir.join("own");
    let o = gaitpred(&["track", mot.to_str().unwrap(), "--out", b.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--speed"), "{}", stderr(&o));
    assert!(!b.exists());
    let o = gaitpred(&[
        "track",
        mot.to_str().unwrap(),
        "--speed",
        "1.325",
        "--nodes",
        "24",
        "--guess",
        a.to_str().unwrap(),
        "--grf-weight",
        "0",
        "--no-figures",
        "--quiet",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sb = json(&b.join("summary.json"));
    assert!(sb["settings"]["tracking"]["source"]
        .as_str()
        .unwrap()
        .ends_with("motion.mot"));
    // a motion file has no ground forces: nothing of them is tracked
    assert!(sb["settings"]["tracking"]["grf_weight"].is_null());
    let its = sb["iterations"].as_u64().unwrap();
    eprintln!("tracking its own motion from its own result: {its} iterations");
    assert!(
        its <= 60,
        "warm-started tracking of its own motion: {its} iterations"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `analyze` of joint angles alone (Winter's): the whole-body motion is reconstructed by
/// tracking into OUT.track and that is analysed; the result's one periodic cycle is complete
/// (a strike at its first frame), so every muscle's timing against the EMG periods is
/// reported. Options for a reconstruction are refused for a full motion, and vice versa.
#[test]
fn analyze_of_joint_angles_reconstructs_the_motion_first() {
    let dir = scratch("analyze-angles");
    let out = dir.join("an");
    let o = gaitpred(&[
        "analyze",
        "winter",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let track = dir.join("an.track");
    assert!(track.join("summary.json").is_file() && track.join("motion.mot").is_file());
    let sj = json(&out.join("summary.json"));
    assert_eq!(sj["reconstructed_from"].as_str(), Some("winter"));
    assert!(sj["motion"].as_str().unwrap().ends_with("motion.mot"));
    let strikes = sj["heel_strikes_r_s"].as_array().unwrap();
    assert_eq!(strikes.len(), 2, "{strikes:?}");
    assert_eq!(strikes[0].as_f64(), Some(0.0));
    let emg = sj["emg_timing"].as_object().unwrap();
    assert_eq!(emg.len(), 8);
    for (m, t) in emg {
        let share = t["activation_share_in_periods"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share), "{m}: {share}");
    }
    let o = gaitpred(&[
        "analyze",
        track.to_str().unwrap(),
        "--speed",
        "1.3",
        "--out",
        dir.join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--speed"), "{}", stderr(&o));
    let o = gaitpred(&[
        "analyze",
        "winter",
        "--grf",
        track.join("grf.mot").to_str().unwrap(),
        "--out",
        dir.join("y").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--grf"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `predict --foot toes`: the second skeleton through the whole command (outputs, figures,
/// OpenSim files); its summary records the eleven coordinates; `simulate`, `export` and
/// `analyze` take that skeleton, and a warm start with the other foot is refused by name
/// instead of reading the result wrongly.
#[test]
fn a_toes_prediction_is_written_simulated_exported_and_analysed() {
    let dir = scratch("toes");
    let out = dir.join("toes");
    let o = gaitpred(&[
        "predict",
        "--gravity",
        "earth",
        "--foot",
        "toes",
        "--nodes",
        "16",
        "--quiet",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}",
        stderr(&o)
    );
    let sj = json(&out.join("summary.json"));
    let coords: Vec<&str> = sj["coordinates"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(coords.len(), 11);
    assert!(coords.contains(&"mtp_dorsiflexion_r") && coords.contains(&"mtp_dorsiflexion_l"));
    let head = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(head
        .lines()
        .next()
        .unwrap()
        .split(',')
        .any(|c| c == "mtp_dorsiflexion_l_rad"));
    let osim = std::fs::read_to_string(out.join("gaitpred.osim")).unwrap();
    assert!(osim.contains("mtp_r") && osim.contains("toes_l"));
    // simulate takes the skeleton the prediction records
    let sim = dir.join("sim");
    let o = gaitpred(&[
        "simulate",
        out.to_str().unwrap(),
        "--strides",
        "1",
        "--quiet",
        "--no-figures",
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sim_head = std::fs::read_to_string(sim.join("trajectory.csv")).unwrap();
    assert!(sim_head
        .lines()
        .next()
        .unwrap()
        .split(',')
        .any(|c| c == "mtp_dorsiflexion_r_rad"));
    // export and analyze take that skeleton too: export rewrites the OpenSim files from
    // trajectory.csv (the same motion, to the CSV's precision), analyze reports the legs' joints
    std::fs::remove_file(out.join("motion.mot")).unwrap();
    let o = gaitpred(&["export", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let mot = std::fs::read_to_string(out.join("motion.mot")).unwrap();
    assert!(mot.contains("mtp_dorsiflexion_l"), "{mot}");
    let an = dir.join("analysis");
    let o = gaitpred(&[
        "analyze",
        out.to_str().unwrap(),
        "--no-figures",
        "--out",
        an.to_str().unwrap(),
    ]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}",
        stderr(&o)
    );
    let head = std::fs::read_to_string(an.join("analysis.csv")).unwrap();
    let cols: Vec<&str> = head.lines().next().unwrap().split(',').collect();
    for c in [
        "mtp_dorsiflexion_r_rad",
        "joint_moment_ankle_dorsiflexion_l_nm",
        "reserve_moment_knee_flexion_r_nm",
    ] {
        assert!(cols.contains(&c), "{c} in {cols:?}");
    }
    // a warm start needs the same foot: the paper's foot from a toes result is refused by name
    let o2 = dir.join("other");
    let a = [
        "predict",
        "--gravity",
        "earth",
        "--guess",
        out.to_str().unwrap(),
        "--out",
        o2.to_str().unwrap(),
    ];
    let o = gaitpred(&a);
    assert_eq!(o.status.code(), Some(1), "{a:?}: {}", stderr(&o));
    assert!(
        stderr(&o).contains("mtp_dorsiflexion_r"),
        "{a:?}: {}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--track-grf-weight` applies to a tracked file (it used to be ignored for files, which were
/// always tracked with weight 1): a result's trajectory.csv has ground forces, tracked with the
/// weight given.
#[test]
fn the_ground_force_weight_applies_to_a_tracked_file() {
    let dir = scratch("track-grf");
    let pred = dir.join("pred");
    let o = quick_prediction(&pred, "3", &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let out = dir.join("tracked");
    let o = gaitpred(&[
        "predict",
        "--gravity",
        "earth",
        "--nodes",
        "8",
        "--max-iter",
        "1",
        "--quiet",
        "--no-figures",
        "--track",
        pred.join("trajectory.csv").to_str().unwrap(),
        "--track-grf-weight",
        "0.25",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let sj = json(&out.join("summary.json"));
    assert_eq!(
        sj["settings"]["tracking"]["grf_weight"].as_f64(),
        Some(0.25)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The list `key` (override records: `muscle_overrides`, `foot_overrides`) of the
/// summary.json in `dir`.
fn recorded_list(dir: &Path, key: &str) -> Vec<String> {
    json(&dir.join("summary.json"))[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} is not a list in {}", dir.display()))
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect()
}

/// `gaitpred simulate RESULT --strides 1 --quiet --no-figures --out OUT EXTRA...`.
fn simulate_one_stride(result: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "simulate",
        result.to_str().unwrap(),
        "--strides",
        "1",
        "--quiet",
        "--no-figures",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    gaitpred(&args)
}

/// `gaitpred predict --config RESULT/config.toml EXTRA... --out OUT`: a result's run again,
/// with the command line's options on top.
fn rerun_with_config(result: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let cfg = result.join("config.toml");
    let mut args = vec!["predict", "--config", cfg.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    gaitpred(&args)
}

/// The `max_isometric_force` of muscle `name` in an exported OpenSim model.
fn osim_fmax(osim: &str, name: &str) -> f64 {
    let at = osim
        .find(&format!("<Millard2012EquilibriumMuscle name=\"{name}\">"))
        .unwrap_or_else(|| panic!("{name} not in the model"));
    let rest = &osim[at..];
    let v = rest.split("<max_isometric_force>").nth(1).unwrap();
    v.split('<').next().unwrap().parse().unwrap()
}

/// `--muscle NAME.PARAM=VALUE`: the changed parameters reach the solved model (its OpenSim
/// file), are recorded in summary.json and config.toml, and `export` and `simulate` rebuild
/// the same muscles from the record (without it they would write the paper's 3883 N soleus);
/// a config file's overrides and the command line's combine, the later value winning.
#[test]
fn changed_muscles_are_solved_recorded_and_rebuilt_by_the_other_commands() {
    let dir = scratch("muscles");
    let a = dir.join("a");
    let o = quick_prediction(
        &a,
        "3",
        &[
            "--no-figures",
            "--muscle",
            "soleus.fmax=1000",
            "--muscle",
            "gastrocnemius.tendon_strain=0.066",
            "--muscle=soleus.fmax=2345.5",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let recorded = |d: &Path| recorded_list(d, "muscle_overrides");
    assert_eq!(
        recorded(&a),
        ["gastrocnemius.tendon_strain=0.066", "soleus.fmax=2345.5"]
    );
    let osim = std::fs::read_to_string(a.join("gaitpred.osim")).unwrap();
    assert_eq!(osim_fmax(&osim, "soleus_r"), 2345.5);
    assert_eq!(osim_fmax(&osim, "soleus_l"), 2345.5);
    assert_eq!(osim_fmax(&osim, "gastrocnemius_r"), 1639.0);
    // export rebuilds the model from the record
    std::fs::remove_file(a.join("gaitpred.osim")).unwrap();
    let o = gaitpred(&["export", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let osim = std::fs::read_to_string(a.join("gaitpred.osim")).unwrap();
    assert_eq!(osim_fmax(&osim, "soleus_l"), 2345.5);
    // simulate too
    let sim = dir.join("sim");
    let o = simulate_one_stride(&a, &sim, &[]);
    assert!(sim.join("summary.json").exists(), "{}", stderr(&o));
    assert_eq!(
        recorded(&sim),
        ["gastrocnemius.tendon_strain=0.066", "soleus.fmax=2345.5"]
    );
    // config.toml records them; the command line's apply on top of the file's
    let cfg = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(
        cfg.contains("\"gastrocnemius.tendon_strain=0.066\"")
            && cfg.contains("\"soleus.fmax=2345.5\""),
        "{cfg}"
    );
    let c = dir.join("c");
    let o = rerun_with_config(&a, &c, &["--muscle", "soleus.fmax=3000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        recorded(&c),
        ["gastrocnemius.tendon_strain=0.066", "soleus.fmax=3000"]
    );
    // a record that does not read is an error naming the file, not the paper's muscles
    let path = a.join("summary.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("soleus.fmax=2345.5", "soleus.fmax=-1")).unwrap();
    let o = gaitpred(&["export", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("summary.json") && stderr(&o).contains("muscle_overrides"),
        "{}",
        stderr(&o)
    );
    // bad values on the command line are named errors before any solve
    for bad in ["soleus.fmax=0", "soleus.stiffness=2", "hamstring.fmax=100"] {
        let o = quick_prediction(&dir.join("bad"), "3", &["--muscle", bad]);
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--muscle") && stderr(&o).contains(bad),
            "{}",
            stderr(&o)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Column `name` of a CSV file's data rows.
fn csv_column(path: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header: Vec<&str> = lines.next().unwrap().split(',').map(str::trim).collect();
    let at = header
        .iter()
        .position(|h| *h == name)
        .unwrap_or_else(|| panic!("{name} not in {}", path.display()));
    lines
        .map(|l| l.split(',').nth(at).unwrap().trim().parse().unwrap())
        .collect()
}

/// `--foot-param PART.PARAM=VALUE`: the changed sole reaches the solve (the written ground
/// forces are those of Eq. 29 with the new stiffness: 4 times the built-in sole's at the same
/// states, since the force is linear in `a`), is recorded in summary.json and config.toml,
/// `simulate` and `export` rebuild the same feet from the record, a config file's overrides
/// and the command line's combine, and bad values are named errors before any solve.
#[test]
fn changed_feet_are_solved_recorded_and_rebuilt_by_the_other_commands() {
    let dir = scratch("feet");
    let a = dir.join("a");
    let o = quick_prediction(
        &a,
        "3",
        &[
            "--no-figures",
            "--foot",
            "toes",
            "--foot-param",
            "sole.stiffness=1e8",
            "--foot-param",
            "mtp.stiffness=50",
            "--foot-param=sole.stiffness=2e8",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let recorded = |d: &Path| recorded_list(d, "foot_overrides");
    assert_eq!(
        recorded(&a),
        ["sole.stiffness=200000000", "mtp.stiffness=50"]
    );
    // the written ground forces against the built-in sole's at the written states
    let plain = gait::model::toes_model(9.81).unwrap();
    let csv = a.join("trajectory.csv");
    let tr = gaitpred::results::read_trajectory(&plain, &csv).unwrap();
    let n = lowlimb_dyn::Skeleton::n_dof(&plain.skeleton);
    let written: Vec<f64> = csv_column(&csv, "grf_vertical_r_n")
        .iter()
        .zip(csv_column(&csv, "grf_vertical_l_n"))
        .map(|(r, l)| r + l)
        .collect();
    assert_eq!(written.len(), tr.states.len());
    let mut loaded = 0;
    for (x, w) in tr.states.iter().zip(&written) {
        let f: f64 = plain
            .foot_forces(&x[..n], &x[n..2 * n])
            .iter()
            .map(|f| f.total[1])
            .sum();
        if f > 1.0 {
            loaded += 1;
            assert!(
                (w / f - 4.0).abs() < 1e-3 * 4.0,
                "{w} N written, built-in sole {f} N"
            );
        }
    }
    assert!(loaded > 0, "no row with a loaded foot");
    // export and simulate rebuild the feet from the record
    std::fs::remove_file(a.join("gaitpred.osim")).unwrap();
    let o = gaitpred(&["export", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let sim = dir.join("sim");
    let o = simulate_one_stride(&a, &sim, &[]);
    assert!(sim.join("summary.json").exists(), "{}", stderr(&o));
    assert_eq!(
        recorded(&sim),
        ["sole.stiffness=200000000", "mtp.stiffness=50"]
    );
    // on other ground (a step) too: the plant has the same feet and muscles
    let step = dir.join("step");
    let o = simulate_one_stride(&a, &step, &["--ground-step", "0.01", "0.5"]);
    assert!(step.join("summary.json").exists(), "{}", stderr(&o));
    assert_eq!(
        recorded(&step),
        ["sole.stiffness=200000000", "mtp.stiffness=50"]
    );
    // config.toml records them; the command line's apply on top of the file's
    let cfg = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(
        cfg.contains("\"sole.stiffness=200000000\"") && cfg.contains("\"mtp.stiffness=50\""),
        "{cfg}"
    );
    let c = dir.join("c");
    let o = rerun_with_config(&a, &c, &["--foot-param", "mtp.stiffness=80"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        recorded(&c),
        ["sole.stiffness=200000000", "mtp.stiffness=80"]
    );
    // a record that does not read is an error naming the file, not the built-in feet
    let path = a.join("summary.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.replace("mtp.stiffness=50", "mtp.stiffness=-5")).unwrap();
    let o = gaitpred(&["export", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("summary.json")
            && stderr(&o).contains("foot_overrides")
            && stderr(&o).contains("mtp.stiffness=-5")
            && stderr(&o).contains("mtp_stiffness_nm_per_rad"),
        "{}",
        stderr(&o)
    );
    // bad values on the command line are named errors before any solve
    for (bad, foot) in [
        ("sole.stiffness=0", "toes"),
        ("sole.softness=2", "toes"),
        ("sole.friction=-1", "paper"),
        ("mtp.stiffness=100", "paper"),
        ("heel.length=0.1", "paper"),
    ] {
        let o = quick_prediction(
            &dir.join("bad"),
            "3",
            &["--foot", foot, "--foot-param", bad],
        );
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--foot-param") && stderr(&o).contains(bad),
            "{}",
            stderr(&o)
        );
        assert!(!dir.join("bad").join("summary.json").exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A goal spec as JSON (as `summary.json` writes it): its name, weight and divisor.
fn goal_of(spec: &serde_json::Value) -> (String, f64, String) {
    (
        spec["kind"]["goal"].as_str().unwrap().to_string(),
        spec["weight"].as_f64().unwrap(),
        spec["per"].as_str().unwrap().to_string(),
    )
}

/// The goals a result records (`summary.json`'s `goals`), by [`goal_of`].
fn recorded_goals(dir: &Path) -> Vec<(String, f64, String)> {
    json(&dir.join("summary.json"))["goals"]
        .as_array()
        .unwrap_or_else(|| panic!("no goals in {}", dir.display()))
        .iter()
        .map(|g| goal_of(&g["spec"]))
        .collect()
}

/// `--preset realistic` minimises the library's `realistic_goals` (Falisse et al.'s three muscle
/// terms); an `--objective` given with it replaces them and keeps the preset's model, and a
/// re-run from the result's config.toml minimises the same goals.
#[test]
fn an_objective_given_with_the_realistic_preset_replaces_its_goals() {
    let dir = scratch("preset-objective");
    let p = dir.join("p");
    let o = quick_prediction(&p, "1", &["--no-figures", "--preset", "realistic"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let want: Vec<(String, f64, String)> = gaitpred::predict::realistic_goals()
        .iter()
        .map(|g| goal_of(&serde_json::to_value(g).unwrap()))
        .collect();
    assert_eq!(recorded_goals(&p), want);
    let names: Vec<&str> = want.iter().map(|g| g.0.as_str()).collect();
    assert_eq!(names, ["metabolic_activation", "effort", "activation_rate"]);
    let q = dir.join("q");
    let o = quick_prediction(
        &q,
        "1",
        &[
            "--no-figures",
            "--preset",
            "realistic",
            "--objective",
            "metabolic=0.01/distance",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let only = vec![("metabolic".to_string(), 0.01, "distance".to_string())];
    assert_eq!(recorded_goals(&q), only);
    // the preset's model stays
    assert_eq!(
        recorded_list(&q, "joint_overrides"),
        recorded_list(&p, "joint_overrides")
    );
    assert_eq!(
        recorded_list(&q, "foot_overrides"),
        ["heel.stiffness=350000000"]
    );
    let c = dir.join("c");
    let o = rerun_with_config(&q, &c, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(recorded_goals(&c), only);
    // a bad objective with the preset is a named error before any solve
    let o = gaitpred(&[
        "predict",
        "--preset",
        "realistic",
        "--objective",
        "metabolism=1",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("metabolism"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--joint-param joints.PARAM=VALUE`: recorded in summary.json and config.toml (the last
/// value per parameter), rebuilt by `simulate` and `export`, shown by `gaitpred model`; the
/// paper's default records none, the realistic preset its own model changes (which the
/// command line's override); bad values are named errors before any solve.
#[test]
fn changed_joints_are_recorded_and_rebuilt_by_the_other_commands() {
    let dir = scratch("joints");
    let recorded = |d: &Path| recorded_list(d, "joint_overrides");
    // the paper's default: the built-in joints, and no other change either
    let d = dir.join("d");
    let o = quick_prediction(&d, "1", &["--no-figures"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(recorded(&d).is_empty(), "{:?}", recorded(&d));
    assert!(recorded_list(&d, "muscle_overrides").is_empty());
    assert!(recorded_list(&d, "foot_overrides").is_empty());
    // the realistic preset: its model's changes, as the library's realistic_model makes them
    let p = dir.join("p");
    let o = quick_prediction(&p, "1", &["--no-figures", "--preset", "realistic"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let model = gaitpred::predict::realistic_model(9.81).unwrap();
    fn texts<T: ToString>(v: &[T]) -> Vec<String> {
        v.iter().map(T::to_string).collect()
    }
    let muscles = texts(model.muscle_overrides());
    assert_eq!(recorded(&p), texts(model.joint_overrides()));
    assert_eq!(recorded(&p), ["joints.damping=0.1", "joints.knee_min=5"]);
    assert_eq!(recorded_list(&p, "muscle_overrides"), muscles);
    assert_eq!(muscles.len(), 2, "{muscles:?}");
    assert_eq!(
        recorded_list(&p, "foot_overrides"),
        ["heel.stiffness=350000000"]
    );
    let a = dir.join("a");
    let o = quick_prediction(
        &a,
        "1",
        &[
            "--no-figures",
            "--preset",
            "realistic",
            "--joint-param",
            "joints.damping=0.3",
            "--joint-param=joints.stiffness=2",
            "--joint-param",
            "joints.damping=0.2",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // the command line's damping overrides the preset's; the preset's knee range stays
    assert_eq!(
        recorded(&a),
        [
            "joints.stiffness=2",
            "joints.damping=0.2",
            "joints.knee_min=5"
        ]
    );
    let cfg = std::fs::read_to_string(a.join("config.toml")).unwrap();
    assert!(
        cfg.contains("joint_param")
            && cfg.contains("\"joints.damping=0.2\"")
            && !cfg.contains("joints.damping=0.3"),
        "{cfg}"
    );
    // a re-run from the file: the file's, then the command line's
    let c = dir.join("c");
    let o = rerun_with_config(&a, &c, &["--joint-param", "joints.limit_stiffness=5000"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        recorded(&c),
        [
            "joints.stiffness=2",
            "joints.damping=0.2",
            "joints.limit_stiffness=5000",
            "joints.knee_min=5"
        ]
    );
    // simulate and export rebuild the joints from the record
    let sim = dir.join("sim");
    let o = simulate_one_stride(&a, &sim, &[]);
    assert!(sim.join("summary.json").exists(), "{}", stderr(&o));
    assert_eq!(
        recorded(&sim),
        [
            "joints.stiffness=2",
            "joints.damping=0.2",
            "joints.knee_min=5"
        ]
    );
    let o = gaitpred(&["export", a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // a record that does not read is an error naming the file, not the built-in joints
    let path = a.join("summary.json");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(
        &path,
        text.replace("joints.damping=0.2", "joints.damping=-2"),
    )
    .unwrap();
    let an = dir.join("an");
    for o in [
        gaitpred(&["export", a.to_str().unwrap()]),
        simulate_one_stride(&a, &dir.join("sim2"), &[]),
        gaitpred(&[
            "analyze",
            a.to_str().unwrap(),
            "--out",
            an.to_str().unwrap(),
        ]),
    ] {
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("summary.json")
                && stderr(&o).contains("joint_overrides")
                && stderr(&o).contains("damping_nms_per_rad"),
            "{}",
            stderr(&o)
        );
    }
    assert!(!dir.join("sim2").join("summary.json").exists());
    assert!(!an.join("summary.json").exists());
    // gaitpred model shows the changed joints
    let o = gaitpred(&[
        "model",
        "--json",
        "--foot",
        "toes",
        "--joint-param",
        "joints.damping=0.1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["passive_joints"]["damping_nms_per_rad"], 0.1);
    assert_eq!(m["passive_joints"]["stiffness_nm_per_rad"], 1.0);
    assert_eq!(m["joint_overrides"][0], "joints.damping=0.1");
    let o = gaitpred(&["model", "--json"]);
    let m: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(m["passive_joints"]["damping_nms_per_rad"], 1.0);
    // bad values are named errors before any solve
    for bad in [
        "joints.damping=-1",
        "joints.viscosity=1",
        "joints.stiffness=NaN",
        "damping",
    ] {
        let o = quick_prediction(&dir.join("bad"), "3", &["--joint-param", bad]);
        assert_eq!(o.status.code(), Some(1), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--joint-param") && stderr(&o).contains(bad),
            "{}",
            stderr(&o)
        );
        assert!(!dir.join("bad").join("summary.json").exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_reads_results_back_to_their_own_summary_and_names_bad_input() {
    let dir = scratch("compare");
    let a = dir.join("a");
    let o = quick_prediction(&a, "300", &["--no-figures"]);
    assert!(
        matches!(o.status.code(), Some(0) | Some(2)),
        "{}",
        stderr(&o)
    );
    let out = dir.join("cmp");
    let o = gaitpred(&[
        "compare",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "--label",
        "first",
        "--label",
        "second",
        "--out",
        out.to_str().unwrap(),
        "--phases",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("first") && text.contains("second"), "{text}");
    assert!(
        text.contains("MSt 10-30") && text.contains("TSw 87-100"),
        "{text}"
    );
    assert_eq!(
        names(&out),
        [
            "compare.csv",
            "compare.png",
            "compare.svg",
            "compare_phases.csv"
        ]
    );
    // two runs x five curves x seven phases
    let phases = std::fs::read_to_string(out.join("compare_phases.csv")).unwrap();
    assert_eq!(phases.lines().count(), 1 + 2 * 5 * 7, "{phases}");
    // The agreement read back from trajectory.csv is summary.json's, computed in memory.
    let sj = json(&a.join("summary.json"));
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 3, "{csv}");
    let head: Vec<&str> = lines[0].split(',').collect();
    let row: Vec<&str> = lines[1].split(',').collect();
    let at = |name: &str| -> f64 {
        row[head.iter().position(|h| *h == name).unwrap()]
            .parse()
            .unwrap()
    };
    for curve in [
        "hip_flexion",
        "knee_flexion",
        "ankle_dorsiflexion",
        "grf_vertical",
        "grf_fore_aft",
    ] {
        let w = &sj["winter_agreement"][curve];
        let r = w["correlation"].as_f64().unwrap();
        assert!((at(&format!("{curve}_r")) - r).abs() < 1e-4, "{curve}");
        let unit = w["unit"].as_str().unwrap().to_lowercase();
        let rms = w["rms_difference"].as_f64().unwrap();
        assert!(
            (at(&format!("{curve}_rms_{unit}")) - rms).abs() < 1e-4,
            "{curve}"
        );
    }
    assert_eq!(row[2], sj["status"].as_str().unwrap());
    match sj["heel_rise_percent"].as_f64() {
        Some(h) => assert!((at("heel_rise_percent") - h).abs() < 0.05),
        None => assert_eq!(row[head.len() - 1], ""),
    }
    // Bad input: exit 1 with the problem named, and nothing written.
    let bad = dir.join("bad");
    let o = gaitpred(&[
        "compare",
        a.to_str().unwrap(),
        "--label",
        "x",
        "--label",
        "y",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("label"), "{}", stderr(&o));
    let missing = dir.join("missing");
    let o = gaitpred(&[
        "compare",
        missing.to_str().unwrap(),
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("trajectory.csv"), "{}", stderr(&o));
    assert!(!bad.exists());
    let _ = std::fs::remove_dir_all(&dir);
}
