//! OpenSim storage files: written and read back by our own reader they equal the trajectory;
//! headers follow OpenSim's storage format; damaged files are named errors.

#![allow(clippy::needless_range_loop)]
use gaitpred::model::paper_model;
use gaitpred::opensim::{read_storage, write_opensim};
use gaitpred::predict::{solve_half_cycle, PredictOptions};
use gaitpred::results::{derive, full_cycle};
use gaitpred::Error;

#[test]
fn storage_files_round_trip_and_follow_the_format() {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes: 8,
        coarse_nodes: 0,
        gravity_m_s2: 9.81,
        max_iterations: 3,
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    let c = full_cycle(&model, &half).unwrap();
    let d = derive(&model, &c);
    let dir = std::env::temp_dir().join(format!("gaitpred-osim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_opensim(&model, &c, &dir).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-8 * (1.0 + b.abs());
    // motion.mot: OpenSim's header, coordinates in degrees, translations in metres.
    let text = std::fs::read_to_string(dir.join("motion.mot")).unwrap();
    let head: Vec<&str> = text.lines().take(7).collect();
    assert_eq!(head[1], "version=1");
    assert_eq!(head[2], format!("nRows={}", c.states.len()));
    assert_eq!(head[3], "nColumns=10");
    assert_eq!(head[4], "inDegrees=yes");
    assert_eq!(head[5], "endheader");
    assert!(head[6].starts_with("time\thip_x\thip_y\ttrunk_angle"));
    let m = read_storage(&dir.join("motion.mot")).unwrap();
    assert!(m.in_degrees);
    for (k, x) in c.states.iter().enumerate() {
        assert!(close(m.times[k], c.times[k]));
        assert!(close(m.rows[k][0], x[0]) && close(m.rows[k][1], x[1]));
        for j in 2..9 {
            assert!(close(m.rows[k][j], x[j].to_degrees()), "row {k} col {j}");
        }
    }
    // states.sto: values and speeds under OpenSim's state paths, activations, fibre lengths.
    let s = read_storage(&dir.join("states.sto")).unwrap();
    let knee = s.column("/jointset/knee_r/knee_flexion_r/value").unwrap();
    let knee_speed = s.column("/jointset/knee_r/knee_flexion_r/speed").unwrap();
    let vasti = s.column("/forceset/vasti_l/activation").unwrap();
    let l = model.layout();
    for (k, x) in c.states.iter().enumerate() {
        assert!(close(knee[k], x[l.legs[0].knee]));
        assert!(close(knee_speed[k], x[l.qd() + l.legs[0].knee]));
        assert!(close(vasti[k], x[l.act() + 8 + 4]));
    }
    // controls.sto and grf.mot.
    let u = read_storage(&dir.join("controls.sto")).unwrap();
    assert_eq!(u.labels.len(), 16);
    assert!(close(u.rows[3][0], c.controls[3][0]));
    let g = read_storage(&dir.join("grf.mot")).unwrap();
    let vy = g.column("ground_force_l_vy").unwrap();
    for k in 0..c.states.len() {
        assert!(close(vy[k], d.grf_n[1][k][1]));
    }
    let xml = std::fs::read_to_string(dir.join("external_loads.xml")).unwrap();
    assert!(xml.contains("<applied_to_body>foot_r</applied_to_body>"));
    // Damaged files: fewer rows than nRows; a value that is not a number.
    let bad = dir.join("bad.mot");
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(&bad, lines[..lines.len() - 1].join("\n")).unwrap();
    assert!(
        matches!(read_storage(&bad), Err(Error::Data { reason, .. }) if reason.contains("nRows"))
    );
    let mut rows: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    rows[8] = rows[8].replacen('\t', "\tx", 1);
    std::fs::write(&bad, rows.join("\n")).unwrap();
    assert!(matches!(
        read_storage(&bad),
        Err(Error::Data { row: Some(_), .. })
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The coefficients of a muscle's `MultivariatePolynomialFunction` in `gaitpred.osim`.
fn coefficients(xml: &str, muscle: &str) -> Vec<f64> {
    let start = xml
        .find(&format!("<Millard2012EquilibriumMuscle name=\"{muscle}\">"))
        .unwrap_or_else(|| panic!("no muscle {muscle}"));
    let rest = &xml[start..];
    let a = rest.find("<coefficients>").unwrap() + "<coefficients>".len();
    let b = rest.find("</coefficients>").unwrap();
    rest[a..b]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// gaitpred.osim: every body, joint, muscle and contact point; each muscle's length polynomial
/// is the model's path (constant = length in standing, slopes = central differences of the
/// model's lengths, in OpenSim's order: last input first); the skeleton's joint tree is found
/// from its kinematics also when its coordinates are renumbered; grf.mot's force, centre of
/// pressure and free torque reproduce the moment of the foot's point forces about the origin.
#[test]
fn model_file_and_ground_loads_reproduce_the_model() {
    let model = paper_model(9.81).unwrap();
    let (xml, tangent_error) = gaitpred::opensim::osim_model(&model).unwrap();
    assert!(tangent_error < 1e-12, "paths are linear: {tangent_error}");
    assert_eq!(xml.matches("<Body name=").count(), 7);
    assert_eq!(xml.matches("<CustomJoint name=").count(), 7);
    assert_eq!(xml.matches("<Millard2012EquilibriumMuscle ").count(), 16);
    assert_eq!(xml.matches("<ContactSphere ").count(), 20);
    assert!(xml.contains("<gravity>0.0 -9.81 0.0</gravity>"));
    // the knee turns the shank backwards: slope -1 on knee_flexion
    let knee = &xml[xml.find("<CustomJoint name=\"knee_r\">").unwrap()..];
    assert!(knee[..knee.find("</CustomJoint>").unwrap()]
        .contains("<coordinates>knee_flexion_r</coordinates><axis>0 0 1</axis><LinearFunction name=\"function\"><coefficients>-1.0 0</coefficients>"));
    let l = model.layout();
    let names = model.muscle_names();
    for i in 0..model.n_muscles() {
        let c = coefficients(&xml, &names[i]);
        let js = l.angles_of(i);
        let len = |q: &[f64]| model.muscle_lengths(q)[i];
        let zero = vec![0.0; 9];
        assert!((c[0] - len(&zero)).abs() < 1e-12, "{}: L(0)", names[i]);
        for (b, &j) in js.iter().enumerate() {
            let mut qp = zero.clone();
            let mut qm = zero.clone();
            qp[j] = 0.1;
            qm[j] = -0.1;
            let slope = (len(&qp) - len(&qm)) / 0.2;
            assert!((c[3 - b] - slope).abs() < 1e-12, "{} joint {b}", names[i]);
        }
    }
    // renumbered coordinates: the same tree, found from the kinematics
    let paper = paper_model(9.81).unwrap();
    let skeleton =
        lowlimb_dyn::Permuted::new(paper.skeleton.clone(), vec![4, 0, 8, 2, 6, 1, 3, 7, 5])
            .unwrap();
    let permuted =
        gaitpred::model::GaitModel::new(skeleton, paper.leg_muscles, paper.contact).unwrap();
    let (pxml, _) = gaitpred::opensim::osim_model(&permuted).unwrap();
    for j in ["ground_trunk", "hip_r", "knee_l", "ankle_r"] {
        assert!(pxml.contains(&format!("<CustomJoint name=\"{j}\">")), "{j}");
    }
    assert_eq!(
        coefficients(&pxml, "soleus_l"),
        coefficients(&xml, "soleus_l")
    );
    // grf.mot's moment about the origin against the point forces'
    let opts = PredictOptions {
        nodes: 8,
        coarse_nodes: 0,
        gravity_m_s2: 9.81,
        max_iterations: 3,
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    let c = full_cycle(&model, &half).unwrap();
    let dir = std::env::temp_dir().join(format!("gaitpred-osim-m-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    write_opensim(&model, &c, &dir).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("gaitpred.osim")).unwrap(),
        xml
    );
    let g = read_storage(&dir.join("grf.mot")).unwrap();
    let col = |s: &str| g.column(s).unwrap();
    let mut loaded = 0;
    for (side, leg) in ["r", "l"].iter().enumerate() {
        let (fx, fy) = (
            col(&format!("ground_force_{leg}_vx")),
            col(&format!("ground_force_{leg}_vy")),
        );
        let (px, tz) = (
            col(&format!("ground_force_{leg}_px")),
            col(&format!("ground_torque_{leg}_z")),
        );
        for (k, x) in c.states.iter().enumerate() {
            let ff = model.foot_forces(&x[..9], &x[9..18]);
            let m: f64 = ff[side]
                .points
                .iter()
                .map(|(p, f)| p[0] * f[1] - p[1] * f[0])
                .sum();
            assert!(
                (px[k] * fy[k] + tz[k] - m).abs() < 1e-6 * (1.0 + m.abs()),
                "{leg} row {k}"
            );
            assert!((fx[k] - ff[side].total[0]).abs() < 1e-6 * (1.0 + fx[k].abs()));
            loaded += usize::from(fy[k] > 50.0);
        }
    }
    assert!(loaded > 0, "no loaded foot in the test trajectory");
    let _ = std::fs::remove_dir_all(&dir);
}
