//! `gaitpred model`: the printed model agrees with the data it claims to print.

use musculo_core::MusclePath;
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
    // Table 2 of the paper (published data): F_max (N), L_ceopt (m), L_slack (m), a0 (m) and
    // |a_hip|, |a_knee|, |a_ankle| (m).
    let table2: [(&str, [f64; 7]); 8] = [
        ("psoas", [821.0, 0.102, 0.142, 0.248, 0.050, 0.0, 0.0]),
        ("glutei", [1705.0, 0.200, 0.157, 0.271, 0.062, 0.0, 0.0]),
        (
            "hamstrings",
            [1770.0, 0.104, 0.334, 0.383, 0.072, 0.034, 0.0],
        ),
        (
            "rectus_femoris",
            [663.0, 0.081, 0.398, 0.474, 0.034, 0.050, 0.0],
        ),
        ("vasti", [7403.0, 0.093, 0.223, 0.271, 0.0, 0.042, 0.0]),
        (
            "gastrocnemius",
            [1639.0, 0.055, 0.420, 0.404, 0.0, 0.020, 0.053],
        ),
        ("soleus", [3883.0, 0.055, 0.245, 0.201, 0.0, 0.0, 0.053]),
        (
            "tibialis_anterior",
            [1528.0, 0.082, 0.317, 0.464, 0.0, 0.0, 0.037],
        ),
    ];
    // The muscle-tendon lengths of the library model, for finite differences.
    let model = gait::paper_model(9.81).unwrap();
    for (i, m) in muscles.iter().enumerate() {
        let name = m["name"].as_str().unwrap();
        let (_, t) = table2
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("muscle {name} not in Table 2"));
        let f = |k: &str| m[k].as_f64().unwrap();
        assert_eq!(f("max_isometric_force_n"), t[0], "{name}");
        assert_eq!(f("optimal_fiber_length_m"), t[1], "{name}");
        assert_eq!(f("tendon_slack_length_m"), t[2], "{name}");
        assert_eq!(f("table2_a0_m"), t[3], "{name}");
        assert!(
            (f("slack_plus_optimal_m") - (t[1] + t[2])).abs() < 1e-12,
            "{name}"
        );
        // Moment arms are -dL_mt/dphi: central differences of the library's muscle-tendon
        // length about standing (and about a flexed pose: the paths are linear, so the same).
        let path = &model.muscle(i).path;
        let arms = m["standing_moment_arms_m"].as_array().unwrap();
        for pose in [[0.0, 0.0, 0.0], [0.4, -0.7, 0.2]] {
            for j in 0..3 {
                let h = 1e-6;
                let (mut up, mut dn) = (pose, pose);
                up[j] += h;
                dn[j] -= h;
                let fd = -(path.length(&up) - path.length(&dn)) / (2.0 * h);
                let arm = arms[j].as_f64().unwrap();
                assert!((arm - fd).abs() < 1e-8, "{name} joint {j}: {arm} vs {fd}");
                // Table 2 gives the magnitudes of the length coefficients.
                assert!((arm.abs() - t[4 + j]).abs() < 1e-12, "{name} joint {j}");
            }
        }
        let standing = path.length(&[0.0, 0.0, 0.0]);
        assert!((f("standing_length_m") - standing).abs() < 1e-12, "{name}");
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
