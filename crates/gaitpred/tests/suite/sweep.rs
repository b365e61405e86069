//! Sweep bookkeeping: shards partition the plan exactly, merging shards gives the table of an
//! unsharded run, a rerun skips finished cells, and a stopped sweep loses no finished cell.
//! (Tiny cells, 8 nodes and a few iterations: the solves need not succeed for this.)

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use gaitpred::predict::{GaitConstraint, PredictOptions, Symmetry};
use gaitpred::sweep::{merge, run, Cell, CellRun, Plan, Shard};

fn plan() -> Plan {
    Plan {
        speeds: vec![1.2, 1.0],
        gravities: vec![9.81, 3.71],
        gaits: vec![GaitConstraint::Any, GaitConstraint::Run],
        symmetries: vec![Symmetry::Half],
        base: PredictOptions {
            nodes: 8,
            coarse_nodes: 0,
            max_iterations: 4,
            ..PredictOptions::default()
        },
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gaitpred-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn shards_partition_the_plan() {
    let p = plan();
    let all: Vec<String> = p.chains().concat().iter().map(Cell::name).collect();
    assert_eq!(all.len(), 8);
    for n in 1..=6 {
        let mut seen: Vec<String> = (1..=n)
            .flat_map(|i| {
                Shard { index: i, count: n }
                    .chains(&p)
                    .concat()
                    .iter()
                    .map(Cell::name)
                    .collect::<Vec<_>>()
            })
            .collect();
        seen.sort();
        let mut want = all.clone();
        want.sort();
        assert_eq!(seen, want, "{n} shards");
    }
    // Chains are in ascending speed whatever the order given.
    for chain in p.chains() {
        assert!(chain.windows(2).all(|w| w[0].speed_m_s < w[1].speed_m_s));
    }
    for bad in ["0/2", "3/2", "1/0", "x", "1-2"] {
        assert!(Shard::parse(bad).is_err(), "{bad}");
    }
    assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
}

#[test]
fn sharded_runs_merge_to_the_unsharded_table_and_reruns_skip() {
    let p = plan();
    let never = || false;
    let quiet = |_: &Cell, _: &CellRun| {};
    let whole = scratch("whole");
    run(&p, &whole, Shard::ALL, 2, false, &never, &quiet).unwrap();
    let split = scratch("split");
    for i in 1..=3 {
        run(
            &p,
            &split,
            Shard { index: i, count: 3 },
            1,
            false,
            &never,
            &quiet,
        )
        .unwrap();
    }
    let a = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let b = std::fs::read_to_string(split.join("sweep.csv")).unwrap();
    assert_eq!(a.lines().count(), 1 + 8);
    assert_eq!(a, b, "merged shards differ from the unsharded table");
    // A rerun solves nothing and leaves every cell as it was.
    let before =
        std::fs::read_to_string(whole.join("cells/g9.810_v1.000_any_half/summary.json")).unwrap();
    let runs = Mutex::new(Vec::new());
    let record = |c: &Cell, r: &CellRun| runs.lock().unwrap().push((c.name(), r.clone()));
    run(&p, &whole, Shard::ALL, 1, false, &never, &record).unwrap();
    let runs = runs.into_inner().unwrap();
    assert_eq!(runs.len(), 8);
    assert!(runs.iter().all(|(_, r)| *r == CellRun::Skipped), "{runs:?}");
    let after =
        std::fs::read_to_string(whole.join("cells/g9.810_v1.000_any_half/summary.json")).unwrap();
    assert_eq!(before, after);
    assert_eq!(merge(&whole).unwrap().len(), 8);
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&split);
}

#[test]
fn a_stopped_sweep_keeps_its_finished_cells_and_resumes() {
    let p = plan();
    let dir = scratch("stop");
    let solved = AtomicUsize::new(0);
    let count = |_: &Cell, r: &CellRun| {
        if matches!(r, CellRun::Solved(_)) {
            solved.fetch_add(1, Ordering::SeqCst);
        }
    };
    // Stop once three cells are done (one chain at a time).
    let stop = || solved.load(Ordering::SeqCst) >= 3;
    let rows = run(&p, &dir, Shard::ALL, 1, false, &stop, &count).unwrap();
    assert_eq!(rows.len(), 3, "finished cells in the table");
    // Every finished cell is complete; nothing half-written is left.
    for r in &rows {
        let d = dir.join("cells").join(&r.cell);
        assert!(d.join("trajectory.csv").is_file() && d.join("summary.json").is_file());
    }
    let leftovers: Vec<String> = std::fs::read_dir(dir.join("cells"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    // The rerun solves the other five and skips the three.
    let runs = Mutex::new(Vec::new());
    let record = |c: &Cell, r: &CellRun| runs.lock().unwrap().push((c.name(), r.clone()));
    let rows = run(&p, &dir, Shard::ALL, 1, false, &|| false, &record).unwrap();
    assert_eq!(rows.len(), 8);
    let runs = runs.into_inner().unwrap();
    let skipped = runs.iter().filter(|(_, r)| *r == CellRun::Skipped).count();
    assert_eq!(skipped, 3, "{runs:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_plan_with_repeated_cells_is_refused() {
    let mut p = plan();
    p.gravities = vec![1.62, 1.6201];
    assert!(
        matches!(p.validate(), Err(gaitpred::Error::InvalidOption { field, .. }) if field == "plan")
    );
    let mut p = plan();
    p.gaits = vec![GaitConstraint::Any, GaitConstraint::Any];
    assert!(p.validate().is_err());
}
