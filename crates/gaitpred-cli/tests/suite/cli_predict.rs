//! `gaitpred predict` and `gaitpred simulate` on the command line: bad input gives a named error
//! and exit status 1; a solve that fails (here: an iteration limit of 3) still writes its best
//! iterate and a summary saying why, with exit status 2; simulate reads those outputs back.

use std::process::Command;

fn gaitpred(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(args)
        .output()
        .expect("run gaitpred")
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

#[test]
fn bad_options_are_named_errors_with_status_1() {
    for (args, word) in [
        (vec!["predict", "--speed", "-1"], "speed"),
        (vec!["predict", "--gravity", "jupiter"], "gravity"),
        (vec!["predict", "--nodes", "7"], "nodes"),
        (vec!["predict", "--exponent", "NaN"], "exponent"),
        (vec!["predict", "--guess", "/nonexistent/dir"], "guess"),
        (vec!["simulate", "/nonexistent/dir"], "cannot read"),
        (vec!["predict", "--objective", "metabolism=1"], "metabolism"),
        (vec!["predict", "--max-grf", "0.9"], "max-grf"),
        (vec!["predict", "--max-grf", "NaN"], "max-grf"),
        (
            vec!["predict", "--objective", "effort=1", "--exponent", "3"],
            "exponent",
        ),
        (vec!["predict", "--preset", "fancy"], "preset"),
    ] {
        let o = gaitpred(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(word), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_failed_solve_still_writes_its_best_iterate() {
    let dir = std::env::temp_dir().join(format!("gaitpred-cli-fail-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let o = gaitpred(&[
        "predict",
        "--gravity",
        "earth",
        "--nodes",
        "8",
        "--coarse-nodes",
        "0",
        "--max-iter",
        "3",
        "--quiet",
        "--no-figures",
        "--out",
        d,
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "max_iterations");
    assert!(s["status_detail"]
        .as_str()
        .unwrap()
        .contains("iteration limit"));
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 9, "header and 9 node rows");
    // No temporary files are left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.contains(".partial"), "left {name}");
    }
    // simulate reads the result back (a short run of a 3-iteration iterate: it may fall); the
    // exit status says whether the integration failed: 2 exactly when the summary says so
    let sim = dir.join("sim");
    let o = gaitpred(&[
        "simulate",
        d,
        "--out",
        sim.to_str().unwrap(),
        "--no-figures",
    ]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("summary.json")).unwrap()).unwrap();
    let outcome = s["outcome"].as_str().unwrap();
    assert!(
        ["completed", "fell", "integration_failure"].contains(&outcome),
        "{outcome}"
    );
    let want = if outcome == "integration_failure" {
        2
    } else {
        0
    };
    assert_eq!(o.status.code(), Some(want), "{outcome}: {}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}
