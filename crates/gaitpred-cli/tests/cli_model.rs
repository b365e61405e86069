//! `gaitpred model`: the printed model agrees with the data it claims to print.

use std::process::Command;

fn gaitpred(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(args)
        .output()
        .expect("run gaitpred")
}

#[test]
fn model_json_describes_the_built_in_model() {
    let out = gaitpred(&["model", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["total_mass_kg"].as_f64().unwrap() - 70.0).abs() < 1e-9);
    assert_eq!(v["gravity_m_s2"].as_f64().unwrap(), 9.81);
    let segments = v["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 7);
    let mass: f64 = segments
        .iter()
        .map(|s| s["mass_kg"].as_f64().unwrap())
        .sum();
    assert!((mass - 70.0).abs() < 1e-9);
    assert_eq!(v["muscle_names"].as_array().unwrap().len(), 16);
    let muscles = v["muscles"].as_array().unwrap();
    assert_eq!(muscles.len(), 8);
    for m in muscles {
        let c = m["length_coefficients_m"].as_array().unwrap();
        let a0 = m["table2_a0_m"].as_f64().unwrap();
        let ankle = c[2].as_f64().unwrap();
        // standing length = Table 2 a0 plus the 90 degree ankle offset (docs/model.md)
        let standing = m["standing_length_m"].as_f64().unwrap();
        assert!((standing - (a0 + ankle * std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
        let arms = m["standing_moment_arms_m"].as_array().unwrap();
        for j in 0..3 {
            assert_eq!(arms[j].as_f64().unwrap(), -c[j].as_f64().unwrap());
        }
        let sum = m["tendon_slack_length_m"].as_f64().unwrap()
            + m["optimal_fiber_length_m"].as_f64().unwrap();
        assert!((m["slack_plus_optimal_m"].as_f64().unwrap() - sum).abs() < 1e-12);
    }
    assert_eq!(v["contact_points_m"].as_array().unwrap().len(), 10);
}

#[test]
fn model_text_and_gravity_option() {
    let out = gaitpred(&["model", "--gravity", "moon"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("gravity 1.620") && text.contains("total mass 70.00 kg"));
    assert!(text.contains("tibialis_anterior"));
    let bad = gaitpred(&["model", "--gravity", "-3"]);
    assert!(!bad.status.success());
    let err = String::from_utf8(bad.stderr).unwrap();
    assert!(err.contains("--gravity") && err.contains("-3"), "{err}");
}
