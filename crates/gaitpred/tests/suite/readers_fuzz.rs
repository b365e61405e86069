//! Every reader of user files, fed damaged files: random truncation, random bytes, random
//! numbers in random cells, deleted lines. Never a panic; always a named error or a read whose
//! values are all finite and whose times increase.

use std::path::PathBuf;
use std::sync::OnceLock;

use gaitpred::model::paper_model;
use gaitpred::predict::{solve_half_cycle, PredictOptions};
use gaitpred::results::{load_guess, read_trajectory, write_outputs};
use gaitpred::Error;
use proptest::prelude::*;

/// A real trajectory.csv (an 8-node prediction stopped after 2 iterations), made once.
fn base_csv() -> &'static str {
    static CSV: OnceLock<String> = OnceLock::new();
    CSV.get_or_init(|| {
        let model = paper_model(9.81).unwrap();
        let opts = PredictOptions {
            nodes: 8,
            coarse_nodes: 0,
            gravity_m_s2: 9.81,
            max_iterations: 2,
            ..PredictOptions::default()
        };
        let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
        let dir = scratch("base");
        write_outputs(&model, &half, &dir, None).unwrap();
        let text = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        text
    })
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gaitpred-fuzz-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Reads `bytes` as a trajectory and as a guess; panics only if a reader panics or returns
/// something invalid.
fn check(bytes: &[u8], case: &str) -> Result<(), TestCaseError> {
    let model = paper_model(9.81).unwrap();
    let dir = scratch(case);
    let p = dir.join("trajectory.csv");
    std::fs::write(&p, bytes).unwrap();
    match read_trajectory(&model, &p) {
        Ok(tr) => {
            prop_assert!(tr.states.len() >= 2);
            prop_assert!(tr.states.iter().flatten().all(|v| v.is_finite()));
            prop_assert!(tr
                .controls
                .iter()
                .flatten()
                .all(|v| (0.0..=1.0).contains(v)));
            prop_assert!(tr.times.windows(2).all(|w| w[1] > w[0]));
        }
        Err(Error::Data { path, .. }) => prop_assert_eq!(path, p.clone()),
        Err(Error::Io { action, .. }) => prop_assert_eq!(action, "read"),
        Err(e) => prop_assert!(false, "unexpected error kind: {e}"),
    }
    // The guess reader may also refuse a file that is not one full cycle.
    match load_guess(&model, &p, gaitpred::predict::Symmetry::Half) {
        Ok(_) | Err(Error::Data { .. } | Error::Io { .. } | Error::InvalidGuess(_)) => {}
        Err(e) => prop_assert!(false, "unexpected error kind: {e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn truncated_files(frac in 0.0f64..1.0) {
        let b = base_csv().as_bytes();
        let cut = ((b.len() as f64) * frac) as usize;
        check(&b[..cut], "trunc")?;
    }

    #[test]
    fn random_bytes(edits in proptest::collection::vec((0.0f64..1.0, any::<u8>()), 1..8)) {
        let mut b = base_csv().as_bytes().to_vec();
        for (at, byte) in edits {
            let i = ((b.len() as f64) * at) as usize % b.len();
            b[i] = byte;
        }
        check(&b, "bytes")?;
    }

    #[test]
    fn random_numbers_in_cells(
        row in 1usize..10,
        col in 0usize..400,
        value in prop_oneof![
            Just("nan".to_string()),
            Just("inf".to_string()),
            Just("-inf".to_string()),
            Just("1e400".to_string()),
            Just(String::new()),
            Just("0x10".to_string()),
            any::<f64>().prop_map(|v| format!("{v}")),
            (-1e3f64..1e3).prop_map(|v| format!("{v:e}")),
        ],
    ) {
        let text = base_csv();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let r = row % lines.len();
        let mut cells: Vec<String> = lines[r].split(',').map(str::to_string).collect();
        let c = col % cells.len();
        cells[c] = value;
        lines[r] = cells.join(",");
        check(lines.join("\n").as_bytes(), "cells")?;
    }

    #[test]
    fn deleted_lines(drop in proptest::collection::vec(0usize..12, 1..4)) {
        let text = base_csv();
        let lines: Vec<&str> = text
            .lines()
            .enumerate()
            .filter(|(i, _)| !drop.contains(i))
            .map(|(_, l)| l)
            .collect();
        check(lines.join("\n").as_bytes(), "lines")?;
    }
}
