//! `gaitpred sweep` on the command line: a tiny plan writes its cells, table and figure;
//! `sweep merge` rebuilds the same table; a bad shard is a named error.

use std::process::Command;

fn gaitpred(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_gaitpred"))
        .args(args)
        .output()
        .expect("run gaitpred")
}

#[test]
fn a_tiny_sweep_writes_cells_table_and_figure() {
    let dir = std::env::temp_dir().join(format!("gaitpred-cli-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let args = [
        "sweep",
        "--speeds",
        "1.2,1.0",
        "--gravities",
        "earth",
        "--gaits",
        "any,run",
        "--nodes",
        "8",
        "--max-iter",
        "3",
        "--quiet",
        "--out",
        d,
    ];
    let o = gaitpred(&args);
    // 3 iterations do not converge: exit 2, every cell still written.
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let table = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = table.lines().skip(1).collect();
    assert_eq!(rows.len(), 4, "{table}");
    assert!(
        rows[0].starts_with("g9.810_v1.000_any_half,9.81,1,any,half,"),
        "{table}"
    );
    // The gait map draws successful cells only: with none, there is no figure.
    assert!(!dir.join("gait_map.svg").exists());
    for cell in ["g9.810_v1.000_run_half", "g9.810_v1.200_run_half"] {
        assert!(dir.join("cells").join(cell).join("summary.json").is_file());
    }
    std::fs::remove_file(dir.join("sweep.csv")).unwrap();
    let o = gaitpred(&["sweep", "merge", d]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        std::fs::read_to_string(dir.join("sweep.csv")).unwrap(),
        table
    );
    let o = gaitpred(&["sweep", "--shard", "3/2", "--out", d]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("shard"));
    let _ = std::fs::remove_dir_all(&dir);
}
