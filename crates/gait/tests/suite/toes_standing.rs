//! The foot with toes standing flat: with all joint angles zero the ten sole points of each
//! foot (seven on the hindfoot, three on the toes) are at one height, so each carries the same
//! force `a d^3` (Eq. 29 at rest). At the depth `d = (W / (20 a))^(1/3)` the soles carry the body
//! weight `W` exactly, the toes 3/10 of it: a closed form of the contact law, independent of how
//! the points were shared out over the two bodies.

use gait::model::{paper_model, toes_model};

#[test]
fn standing_flat_the_soles_carry_body_weight_and_the_toes_their_share() {
    let m = toes_model(9.81).unwrap();
    let w = m.body_weight_n();
    let a = 5.0e7; // the paper's sole stiffness (N/m^3)
    let d = (w / (20.0 * a)).cbrt();
    let mut q = m.skeleton.standing_pose();
    q[1] -= d;
    let f = m.foot_forces(&q, &[0.0; 11]);
    let total: f64 = f.iter().map(|ff| ff.total[1]).sum();
    assert!((total - w).abs() < 1e-9 * w, "{total} vs {w}");
    for ff in &f {
        assert_eq!(ff.points.len(), 10);
        // the points in front of the MTP axis are the toes': the last three, heel to toe
        let toes: f64 = ff.points[7..].iter().map(|(_, p)| p[1]).sum();
        assert!(
            (toes - 0.3 * w / 2.0).abs() < 1e-9 * w,
            "toes carry {toes} N"
        );
        for (_, p) in &ff.points {
            assert!((p[1] - a * d * d * d).abs() < 1e-9 * w);
        }
    }
    // the same posture on the paper's one-segment foot carries the same load
    let paper = paper_model(9.81).unwrap();
    let mut qp = paper.skeleton.standing_pose();
    qp[1] -= d;
    let fp: f64 = paper
        .foot_forces(&qp, &[0.0; 9])
        .iter()
        .map(|ff| ff.total[1])
        .sum();
    assert!((fp - total).abs() < 1e-9 * w);
    // toes lifted by 0.8 rad take their points off the ground (the one nearest the MTP axis is
    // 1.5 cm in front of it and rises 1.1 cm, more than the 8.8 mm depth): the hindfoot carries 7/10
    let mut lifted = q.clone();
    lifted[6] = 0.8;
    lifted[10] = 0.8;
    let fl: f64 = m
        .foot_forces(&lifted, &[0.0; 11])
        .iter()
        .map(|ff| ff.total[1])
        .sum();
    assert!((fl - 0.7 * w).abs() < 1e-9 * w, "{fl}");
}
