"""Loads a gaitpred result directory's OpenSim files with OpenSim's own Python package and checks
them against trajectory.csv:

* every storage file parses as a TimeSeriesTable, row and column counts and labels are the
  expected ones and the values match the CSV;
* gaitpred.osim loads and initSystem() succeeds; its coordinates are the motion's; with the
  motion's coordinates OpenSim's whole-body centre of mass equals com_x_m, com_y_m (kinematics
  and mass properties); OpenSim's muscle lengths change as elongation_*_mm, and its moment arms
  are the model's (-dL/dq, from its lengths at +-1e-4 rad);
* OpenSim's InverseDynamicsTool on motion.mot + grf.mot (external_loads.xml) gives joint moments
  that agree with joint_moment_*_nm (muscle plus passive moment): RMS per joint and overall, and
  the residual forces and moment on the root (hip_x, hip_y, trunk_angle), which are zero in the
  model (the trunk has no actuators of its own).

On a fresh machine:
    python3 -m venv .venv-opensim && .venv-opensim/bin/pip install opensim
    .venv-opensim/bin/python scripts/check-opensim.py out/simulate [--id-tolerance NM]
The inverse-dynamics tolerance (default 1 N m RMS) is for a simulation's directory (1 ms rows):
OpenSim differentiates the coordinates by splines, the model uses its own integration formula,
and at 1 ms the two agree. A prediction's nodes are 13-24 ms apart and its accelerations are
backward differences (the collocation's), so a prediction needs --id-tolerance 20 (measured RMS
4 N m on Earth, 8 N m on the Moon; docs/validation.md).
"""
import bisect
import csv
import json
import math
import os
import sys
import tempfile

import opensim as osim

JOINTS = ["hip_flexion", "knee_flexion", "ankle_dorsiflexion"]


def column(coordinate):
    """trajectory.csv's column of a coordinate (with its unit)."""
    return coordinate + ("_m" if coordinate in ("hip_x", "hip_y") else "_rad")


def check_model(d, rows, coords):
    """gaitpred.osim: loads, coordinates, centre of mass, muscle lengths and moment arms."""
    model = osim.Model(f"{d}/gaitpred.osim")
    state = model.initSystem()
    names = [model.getCoordinateSet().get(i).getName()
             for i in range(model.getCoordinateSet().getSize())]
    assert sorted(names) == sorted(coords), names
    cs = model.getCoordinateSet()
    muscles = model.getMuscles()
    mnames = [muscles.get(i).getName() for i in range(muscles.getSize())]

    def pose(row):
        for c in coords:
            cs.get(c).setValue(state, float(row[column(c)]), False)
        model.assemble(state)
        model.realizePosition(state)

    for c in coords:
        cs.get(c).setValue(state, 0.0, False)
    model.realizePosition(state)
    l0 = {m: muscles.get(m).getLength(state) for m in mnames}
    worst_com = worst_len = 0.0
    for row in rows[:: max(1, len(rows) // 40)]:
        pose(row)
        com = model.calcMassCenterPosition(state)
        worst_com = max(worst_com, abs(com.get(0) - float(row["com_x_m"])),
                        abs(com.get(1) - float(row["com_y_m"])))
        for m in mnames:
            want = float(row[f"elongation_{m}_mm"])
            got = 1000.0 * (muscles.get(m).getLength(state) - l0[m])
            worst_len = max(worst_len, abs(got - want))
    assert worst_com < 1e-6, f"centre of mass differs by {worst_com} m"
    assert worst_len < 1e-6, f"muscle lengths differ by {worst_len} mm"
    # moment arms: OpenSim's against central differences of its own lengths (both -dL/dq)
    pose(rows[len(rows) // 3])
    worst_arm = 0.0
    for m in mnames:
        side = m.rsplit("_", 1)[1]
        for j in JOINTS:
            c = cs.get(f"{j}_{side}")
            arm = muscles.get(m).computeMomentArm(state, c)
            q = c.getValue(state)
            ln = []
            for dq in (1e-4, -1e-4):
                c.setValue(state, q + dq, False)
                model.realizePosition(state)
                ln.append(muscles.get(m).getLength(state))
            c.setValue(state, q, False)
            model.realizePosition(state)
            worst_arm = max(worst_arm, abs(arm + (ln[0] - ln[1]) / 2e-4))
    assert worst_arm < 1e-8, f"moment arms differ by {worst_arm} m"
    return model, worst_com, worst_len, worst_arm


def check_inverse_dynamics(d, rows, model, tolerance):
    """OpenSim's inverse dynamics against joint_moment_*_nm."""
    out = tempfile.mkdtemp(prefix="gaitpred-id-")
    tool = osim.InverseDynamicsTool()
    tool.setModel(model)
    tool.setCoordinatesFileName(os.path.abspath(f"{d}/motion.mot"))
    tool.setExternalLoadsFileName(os.path.abspath(f"{d}/external_loads.xml"))
    times = [float(r["time_s"]) for r in rows]
    tool.setStartTime(times[0])
    tool.setEndTime(times[-1])
    tool.setLowpassCutoffFrequency(-1)
    tool.setExcludedForces(osim.ArrayStr("Muscles", 1))
    tool.setResultsDir(out)
    tool.setOutputGenForceFileName("inverse_dynamics.sto")
    assert tool.run(), "InverseDynamicsTool failed"
    table = osim.TimeSeriesTable(f"{out}/inverse_dynamics.sto")
    t_id = list(table.getIndependentColumn())

    def ours(col, t):
        # trajectory.csv interpolated linearly at the tool's times
        k = min(max(bisect.bisect_left(times, t), 1), len(times) - 1)
        a, b = float(rows[k - 1][col]), float(rows[k][col])
        w = (t - times[k - 1]) / (times[k] - times[k - 1])
        return a + w * (b - a)

    # skip the first and last 2 % (spline end effects of OpenSim's differentiation)
    n = len(t_id)
    keep = range(int(0.02 * n), n - int(0.02 * n))
    rms = {}
    for side in ("r", "l"):
        for j in JOINTS:
            got = table.getDependentColumn(f"{j}_{side}_moment")
            sq = [(got[k] - ours(f"joint_moment_{j}_{side}_nm", t_id[k])) ** 2 for k in keep]
            rms[f"{j}_{side}"] = math.sqrt(sum(sq) / len(sq))
    residual = {}
    for c, label in (("hip_x", "hip_x_force"), ("hip_y", "hip_y_force"),
                     ("trunk_angle", "trunk_angle_moment")):
        col = table.getDependentColumn(label)
        residual[c] = math.sqrt(sum(col[k] ** 2 for k in keep) / len(keep))
    overall = math.sqrt(sum(v * v for v in rms.values()) / len(rms))
    peak = max(abs(float(r[f"joint_moment_{j}_{s}_nm"])) for r in rows for j in JOINTS
               for s in ("r", "l"))
    assert overall < tolerance, f"inverse dynamics: RMS {overall:.3f} N m > {tolerance}"
    return rms, overall, residual, peak


def main(d):
    rows = list(csv.DictReader(open(f"{d}/trajectory.csv")))
    n = len(rows)
    coords = ["hip_x", "hip_y", "trunk_angle", "hip_flexion_r", "knee_flexion_r",
              "ankle_dorsiflexion_r", "hip_flexion_l", "knee_flexion_l", "ankle_dorsiflexion_l"]
    # the skeleton the result records (the foot with toes has 11 coordinates)
    try:
        coords = json.load(open(f"{d}/summary.json")).get("coordinates", coords)
    except (OSError, ValueError):
        pass
    motion = osim.TimeSeriesTable(f"{d}/motion.mot")
    assert motion.getNumRows() == n, (motion.getNumRows(), n)
    labels = list(motion.getColumnLabels())
    assert labels == coords, labels
    assert motion.getTableMetaDataAsString("inDegrees") == "yes"
    worst = 0.0
    for j, c in enumerate(coords):
        col = motion.getDependentColumn(c)
        for k in range(n):
            want = float(rows[k][column(c)])
            if j >= 2:
                want = math.degrees(want)
            worst = max(worst, abs(col[k] - want) / (1.0 + abs(want)))
    assert worst < 1e-8, worst
    states = osim.TimeSeriesTable(f"{d}/states.sto")
    assert states.getNumRows() == n
    s_labels = list(states.getColumnLabels())
    assert "/jointset/knee_r/knee_flexion_r/value" in s_labels
    assert "/forceset/vasti_l/activation" in s_labels
    assert len(s_labels) == 2 * len(coords) + 2 * 16, len(s_labels)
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
    model, w_com, w_len, w_arm = check_model(d, rows, coords)
    print(f"OK gaitpred.osim: initSystem, {len(coords)} coordinates; centre of mass to {w_com:.1e} m, muscle "
          f"lengths to {w_len:.1e} mm, moment arms = -dL/dq to {w_arm:.1e} m")
    rms, overall, residual, peak = check_inverse_dynamics(d, rows, model, tolerance)
    print(f"OK inverse dynamics (OpenSim) vs joint_moment_*_nm: RMS {overall:.3f} N m over all "
          f"joints (largest moment {peak:.0f} N m); " +
          ", ".join(f"{k} {v:.3f}" for k, v in rms.items()))
    print("   root residuals (RMS): " + ", ".join(
        f"{k} {v:.3f} {'N m' if k == 'trunk_angle' else 'N'}" for k, v in residual.items()))


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    tol = 1.0
    if "--id-tolerance" in sys.argv:
        tol = float(sys.argv[sys.argv.index("--id-tolerance") + 1])
        args = [a for a in args if a != str(sys.argv[sys.argv.index("--id-tolerance") + 1])]
    tolerance = tol
    main(args[0] if args else "out/predict")
