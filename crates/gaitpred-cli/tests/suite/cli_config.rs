//! Experiment files: every option of `predict` has a key; a run's own config.toml repeats it
//! bit for bit; the command line takes precedence; malformed files name the file, line and key.

use std::path::PathBuf;
use std::process::Command;

fn gaitpred(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(args)
        .output()
        .expect("run gaitpred")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gaitpred-config-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn every_predict_option_has_a_config_key() {
    let help = String::from_utf8(gaitpred(&["predict", "--help"]).stdout).unwrap();
    let mut options: Vec<String> = help
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("--"))
        .map(|w| {
            w.trim_end_matches(|c: char| !c.is_ascii_alphanumeric() && c != '-')
                .split(['=', '<', ','])
                .next()
                .unwrap()
                .replace('-', "_")
        })
        .filter(|w| !w.is_empty() && w != "help" && w != "config")
        .collect();
    options.sort();
    options.dedup();
    let keys = gaitpred::config::predict_keys();
    assert!(options.len() >= 19, "{options:?}");
    for o in &options {
        assert!(
            keys.contains(o),
            "option --{o} has no config key (keys {keys:?})"
        );
    }
}

#[test]
fn a_runs_config_repeats_it_and_the_command_line_wins() {
    let dir = scratch("repeat");
    let a = dir.join("a");
    let o = gaitpred(&[
        "predict",
        "--gravity",
        "mars",
        "--nodes",
        "8",
        "--max-iter",
        "4",
        "--exponent",
        "2.5",
        "--coarse-min-excitation",
        "0.03",
        "--quiet",
        "--no-figures",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let cfg = a.join("config.toml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert!(
        text.contains("gravity = 3.71")
            && text.contains("exponent = 2.5")
            && text.contains("coarse_min_excitation = 0.03"),
        "{text}"
    );
    let b = dir.join("b");
    let o = gaitpred(&[
        "predict",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        b.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(
        std::fs::read(a.join("trajectory.csv")).unwrap(),
        std::fs::read(b.join("trajectory.csv")).unwrap(),
        "the repeated run differs"
    );
    // An option on the command line replaces the file's.
    let c = dir.join("c");
    let o = gaitpred(&[
        "predict",
        "--config",
        cfg.to_str().unwrap(),
        "--nodes",
        "10",
        "--out",
        c.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["nodes"], 10);
    assert_eq!(s["exponent"], 2.5);
    assert_eq!(s["settings"]["coarse_min_excitation"], 0.03);
    // A coarse floor outside [0, 0.5) is an error naming the option and the value; nothing
    // is written.
    let d = dir.join("d");
    let o = gaitpred(&[
        "predict",
        "--coarse-min-excitation",
        "0.7",
        "--out",
        d.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("coarse_min_excitation") && err.contains("0.7"),
        "{err}"
    );
    assert!(!d.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn malformed_experiment_files_name_the_file_line_and_key() {
    let dir = scratch("bad");
    for (text, line, key) in [
        ("nodes = 8\nspede = 1.0\n", "line 2", "spede"),
        ("speed = 1.0\n\nnodes = \"ten\"\n", "line 3", "nodes"),
        ("gait = \"walk\"\nquiet = 3\n", "line 2", "quiet"),
    ] {
        let f = dir.join("exp.toml");
        std::fs::write(&f, text).unwrap();
        let o = gaitpred(&["predict", "--config", f.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("exp.toml"), "{err}");
        assert!(err.contains(line), "{text:?}: {err}");
        assert!(err.contains(key), "{text:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
