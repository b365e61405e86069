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

fn model_json(args: &[&str]) -> serde_json::Value {
    let out = gaitpred(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn model_prints_the_feet_their_contact_law_and_the_changes_asked_for() {
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    // The paper's foot: Eq. 29-30 with the paper's constants (a = 5e7 N/m^3, b = 1 s/m, mu = 1,
    // v_c = 0.05 m/s) at all 10 points, no MTP joint, nothing changed.
    let v = model_json(&["model", "--json"]);
    assert_eq!(v["foot"], "paper");
    assert!(v["mtp"].is_null());
    let law = &v["sole_law"];
    assert_eq!(f(&law["stiffness_n_per_m3"]), 5e7);
    assert_eq!(f(&law["damping_s_per_m"]), 1.0);
    assert_eq!(f(&law["friction_coefficient"]), 1.0);
    assert_eq!(f(&law["slip_velocity_m_s"]), 0.05);
    assert!(law["heel_stiffness_n_per_m3"].is_null() && law["heel_length_m"].is_null());
    let a: Vec<f64> = law["point_stiffness_n_per_m3"]
        .as_array()
        .unwrap()
        .iter()
        .map(f)
        .collect();
    assert_eq!(a, vec![5e7; 10]);
    assert!(v["foot_overrides"].as_array().unwrap().is_empty());
    let paper_foot_mass = f(&v["segments"][3]["mass_kg"]);
    let paper_foot_length = f(&v["segments"][3]["length_m"]);
    assert_eq!(v["segments"][3]["name"], "foot_r");
    let paper_segments = v["segments"].as_array().unwrap().clone();

    // The foot with toes and three changes: the printed model is the one they ask for.
    let args = [
        "model",
        "--json",
        "--foot",
        "toes",
        "--foot-param",
        "sole.stiffness=2e8",
        "--foot-param",
        "heel.stiffness=3.5e8",
        "--foot-param",
        "mtp.stiffness=100",
        "--muscle",
        "soleus.fmax=3000",
    ];
    let v = model_json(&args);
    assert_eq!(v["foot"], "toes");
    let segments = v["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 9);
    let mass = |name: &str| f(&segments.iter().find(|s| s["name"] == name).unwrap()["mass_kg"]);
    let total: f64 = segments.iter().map(|s| f(&s["mass_kg"])).sum();
    assert!((total - 70.0).abs() < 1e-9, "{total}");
    assert!((f(&v["total_mass_kg"]) - 70.0).abs() < 1e-9);
    // hindfoot and toes share the paper's foot mass and length, split at 0.72 of the
    // heel-to-toe length (docs/model.md section 6); the other segments are the paper's
    assert!((mass("hindfoot_l") + mass("toes_l") - paper_foot_mass).abs() < 1e-12);
    let length = |name: &str| f(&segments.iter().find(|s| s["name"] == name).unwrap()["length_m"]);
    for side in ["r", "l"] {
        let (hind, toes) = (
            length(&format!("hindfoot_{side}")),
            length(&format!("toes_{side}")),
        );
        assert!((hind + toes - paper_foot_length).abs() < 1e-12, "{side}");
        assert!((hind - 0.72 * paper_foot_length).abs() < 1e-12, "{side}");
    }
    for p in &paper_segments {
        let name = p["name"].as_str().unwrap();
        if !name.starts_with("foot") {
            assert_eq!(length(name), f(&p["length_m"]), "{name}");
            assert_eq!(mass(name), f(&p["mass_kg"]), "{name}");
        }
    }
    assert_eq!(v["coordinates"].as_array().unwrap().len(), 11);
    let law = &v["sole_law"];
    assert_eq!(f(&law["stiffness_n_per_m3"]), 2e8);
    assert_eq!(f(&law["heel_stiffness_n_per_m3"]), 3.5e8);
    assert_eq!(f(&law["heel_length_m"]), 0.06);
    // the heel's stiffness at the points within 0.06 m of the rearmost one, the sole's elsewhere
    let points = v["contact_points_m"].as_array().unwrap();
    let x: Vec<f64> = points.iter().map(|p| f(&p[0])).collect();
    let heel = x.iter().cloned().fold(f64::INFINITY, f64::min);
    let a = law["point_stiffness_n_per_m3"].as_array().unwrap();
    assert_eq!(a.len(), points.len());
    let mut heel_points = 0;
    for (xi, ai) in x.iter().zip(a) {
        let want = if xi - heel <= 0.06 + 1e-12 {
            heel_points += 1;
            3.5e8
        } else {
            2e8
        };
        assert_eq!(f(ai), want, "point at x = {xi}");
    }
    assert_eq!(heel_points, 3);
    let mtp = &v["mtp"];
    assert_eq!(f(&mtp["stiffness_nm_per_rad"]), 100.0);
    assert_eq!(f(&mtp["damping_nms_per_rad"]), 0.03);
    // the MTP axis on the sole line at 0.72 of the heel-to-toe length, so both segments carry
    // contact points
    let axis = f(&mtp["axis_m"][0]);
    let toe = x.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (axis - (heel + 0.72 * (toe - heel))).abs() < 1e-12,
        "{axis}"
    );
    assert_eq!(f(&mtp["axis_m"][1]), f(&points[0][1]));
    let on_toes = x.iter().filter(|&&xi| xi > axis).count();
    assert!(
        on_toes > 0 && on_toes < x.len(),
        "{on_toes} points on the toes"
    );
    let soleus = v["muscles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["name"] == "soleus")
        .unwrap();
    assert_eq!(f(&soleus["max_isometric_force_n"]), 3000.0);
    let list = |k: &str| -> Vec<String> {
        v[k].as_array()
            .unwrap()
            .iter()
            .map(|s| s.as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(
        list("foot_overrides"),
        [
            "sole.stiffness=200000000",
            "heel.stiffness=350000000",
            "mtp.stiffness=100"
        ]
    );
    assert_eq!(list("muscle_overrides"), ["soleus.fmax=3000"]);

    // The text says the same.
    let out = gaitpred(
        &args[..1]
            .iter()
            .chain(&args[2..])
            .cloned()
            .collect::<Vec<_>>(),
    );
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for want in [
        "the foot with toes",
        "changed (--foot-param): sole.stiffness=200000000",
        "changed (--muscle): soleus.fmax=3000",
        "a = 2.000e8 N/m^3 (the heel's 3.500e8 within 0.060 m of the heel)",
        "k = 100 N m/rad",
        "toes_r",
    ] {
        assert!(text.contains(want), "{want:?} not in\n{text}");
    }

    // Bad changes are named errors.
    for (bad, words) in [
        (
            vec!["model", "--foot-param", "mtp.stiffness=100"],
            ["--foot-param", "mtp.stiffness"],
        ),
        (
            vec![
                "model",
                "--foot",
                "toes",
                "--foot-param",
                "sole.stiffness=-1",
            ],
            ["sole.stiffness", "-1"],
        ),
        (
            vec!["model", "--foot-param", "heel.colour=3"],
            ["--foot-param", "heel.colour"],
        ),
    ] {
        let out = gaitpred(&bad);
        assert_eq!(out.status.code(), Some(1), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        for w in words {
            assert!(err.contains(w), "{bad:?}: {w:?} not in {err}");
        }
    }
}
