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
    write_opensim(&model, &c, &d, &dir).unwrap();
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
