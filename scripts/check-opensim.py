"""Loads a gaitpred result directory's OpenSim storage files with OpenSim's own Python package
and checks them: every file parses as a TimeSeriesTable, row and column counts agree with
trajectory.csv, the labels are the expected ones and the values match the CSV.

On a fresh machine:
    python3 -m venv .venv-opensim && .venv-opensim/bin/pip install opensim
    .venv-opensim/bin/python scripts/check-opensim.py out/predict
(The .osim model file and OpenSim's inverse dynamics check are not done yet.)
"""
import csv
import math
import sys

import opensim as osim


def main(d):
    rows = list(csv.DictReader(open(f"{d}/trajectory.csv")))
    n = len(rows)
    coords = ["hip_x", "hip_y", "trunk_angle", "hip_flexion_r", "knee_flexion_r",
              "ankle_dorsiflexion_r", "hip_flexion_l", "knee_flexion_l", "ankle_dorsiflexion_l"]
    motion = osim.TimeSeriesTable(f"{d}/motion.mot")
    assert motion.getNumRows() == n, (motion.getNumRows(), n)
    labels = list(motion.getColumnLabels())
    assert labels == coords, labels
    assert motion.getTableMetaDataAsString("inDegrees") == "yes"
    worst = 0.0
    for j, c in enumerate(coords):
        col = motion.getDependentColumn(c)
        for k in range(n):
            want = float(rows[k][c])
            if j >= 2:
                want = math.degrees(want)
            worst = max(worst, abs(col[k] - want) / (1.0 + abs(want)))
    assert worst < 1e-8, worst
    states = osim.TimeSeriesTable(f"{d}/states.sto")
    assert states.getNumRows() == n
    s_labels = list(states.getColumnLabels())
    assert "/jointset/knee_r/knee_flexion_r/value" in s_labels
    assert "/forceset/vasti_l/activation" in s_labels
    assert len(s_labels) == 2 * 9 + 2 * 16, len(s_labels)
    controls = osim.TimeSeriesTable(f"{d}/controls.sto")
    assert controls.getNumColumns() == 16 and controls.getNumRows() == n
    grf = osim.TimeSeriesTable(f"{d}/grf.mot")
    assert grf.getNumColumns() == 18 and grf.getNumRows() == n
    vy = grf.getDependentColumn("ground_force_r_vy")
    worst_f = max(abs(vy[k] - float(rows[k]["grf_vertical_r_n"])) for k in range(n))
    assert worst_f < 1e-5 * 1000, worst_f
    loads = osim.ExternalLoads(f"{d}/external_loads.xml", True)
    assert loads.getSize() == 2, loads.getSize()
    print(f"OK with OpenSim {osim.GetVersion()}: motion.mot ({n} rows, coordinates match the CSV "
          f"to {worst:.1e}), states.sto ({len(s_labels)} state columns), controls.sto, grf.mot "
          f"(vertical force to {worst_f:.1e} N), external_loads.xml ({loads.getSize()} forces)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/predict")
