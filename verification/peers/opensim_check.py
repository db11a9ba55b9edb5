"""synmove's OpenSim export checked by OpenSim itself (the `opensim` package, 4.6).

    python opensim_check.py SYNMOVE RUN_DIR WORK_DIR

SYNMOVE is the synmove binary, RUN_DIR a directory `synmove run` wrote (trace.csv with the
com.* channels), WORK_DIR where the exported files go. The check

1. writes dhm.osim (`synmove model export-osim`), motion.mot and mtu.sto (`synmove
   export-mot`), and reads synmove's own numbers (`synmove model show --json`);
2. loads dhm.osim in OpenSim and compares the total mass, each body's mass and its centre of
   mass in the ground at the default (neutral) pose, the number of coordinates, their names
   and their ranges with synmove's;
3. computes the whole-body COM at three postures of the .mot (its first, middle and last row)
   and compares it with the trace's COM channel (com.x, com.y, com.z) at those times;
4. computes each muscle's path length at neutral and compares it with synmove's l_MTU at
   neutral. Only paths of via points are compared: an MTU whose path has a wrap element (a
   PathWrap in the .osim, or a synmove path other than "via points") is skipped and its name
   printed;
5. reads mtu.sto back (one activation and one force column per MTU, a row per sample).

Tolerances: 1e-6 m for positions and lengths, 1e-9 relative for masses. Exits non-zero with
a message on the first failed check.
"""

import csv
import json
import math
import pathlib
import subprocess
import sys

import opensim as osim

TOL_M = 1e-6


def fail(msg):
    print(f"OpenSim check FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def run(cmd):
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        fail(f"{' '.join(map(str, cmd))} exited with {p.returncode}: {p.stderr}")
    return p.stdout


def read_trace(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.rsplit(" [", 1)[0] for h in rows[0]]
    return names, [[float(x) for x in r] for r in rows[1:] if r]


def vec(v):
    return [v.get(0), v.get(1), v.get(2)]


def main():
    if len(sys.argv) != 4:
        fail("usage: opensim_check.py SYNMOVE RUN_DIR WORK_DIR")
    synmove, run_dir, work = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
    work.mkdir(parents=True, exist_ok=True)
    osim_path, mot_path, sto_path = work / "dhm.osim", work / "motion.mot", work / "mtu.sto"
    run([synmove, "model", "export-osim", "-o", osim_path])
    run([synmove, "export-mot", run_dir, "-o", mot_path, "--sto", sto_path])
    ref = json.loads(run([synmove, "model", "show", "--json"]))

    osim.Logger.setLevelString("warn")
    model = osim.Model(str(osim_path))
    state = model.initSystem()
    print(f"OpenSim {osim.GetVersionAndDate()} loaded {osim_path}")

    # Mass, bodies, COMs at neutral.
    mass = model.getTotalMass(state)
    if abs(mass - ref["mass_kg"]) > 1e-9 * ref["mass_kg"]:
        fail(f"total mass {mass} kg, synmove {ref['mass_kg']} kg")
    bodies = model.getBodySet()
    if bodies.getSize() != len(ref["bodies"]):
        fail(f"{bodies.getSize()} bodies, synmove has {len(ref['bodies'])}")
    model.realizePosition(state)
    worst_body = 0.0
    for b in ref["bodies"]:
        if not bodies.contains(b["name"]):
            fail(f"no body `{b['name']}`")
        body = bodies.get(b["name"])
        if abs(body.getMass() - b["mass_kg"]) > 1e-9 * b["mass_kg"]:
            fail(f"body {b['name']}: mass {body.getMass()} kg, synmove {b['mass_kg']} kg")
        com = vec(body.findStationLocationInGround(state, body.getMassCenter()))
        d = max(abs(x - y) for x, y in zip(com, b["com_neutral_m"]))
        worst_body = max(worst_body, d)
        if d > TOL_M:
            fail(f"body {b['name']}: COM at neutral {com}, synmove {b['com_neutral_m']}")
    print(f"mass {mass:.6f} kg and {len(ref['bodies'])} bodies' masses and COMs agree "
          f"(COM within {worst_body:.1e} m)")

    # Coordinates: number, names (in synmove's order) and ranges.
    coords = model.getCoordinateSet()
    names = [coords.get(i).getName() for i in range(coords.getSize())]
    want = [d["name"] for d in ref["dofs"]]
    # A CustomJoint lists its coordinates in the order of its transform axes (rotations
    # first), so the free base's come rotations first: names and number are compared, not the
    # order.
    if len(names) != len(want) or sorted(names) != sorted(want):
        fail(f"coordinates {names}, synmove {want}")
    for d in ref["dofs"]:
        c = coords.get(d["name"])
        if d["limit_lower"] is None:
            continue
        conv = math.radians if d["limit_unit"] == "deg" else (lambda x: x)
        lo, hi = c.getRangeMin(), c.getRangeMax()
        if abs(lo - conv(d["limit_lower"])) > 1e-7 or abs(hi - conv(d["limit_upper"])) > 1e-7:
            fail(f"coordinate {d['name']}: range [{lo}, {hi}], synmove "
                 f"[{d['limit_lower']}, {d['limit_upper']}] {d['limit_unit']}")
    print(f"{len(names)} coordinates with synmove's names and ranges")

    # Muscle path lengths at neutral (the default state: every coordinate 0).
    muscles = model.getMuscles()
    ref_mtus = {m["name"]: m for m in ref["mtus"]}
    if muscles.getSize() != len(ref_mtus):
        fail(f"{muscles.getSize()} muscles, synmove has {len(ref_mtus)} MTUs")
    compared, skipped, worst_len = 0, [], 0.0
    for i in range(muscles.getSize()):
        m = muscles.get(i)
        r = ref_mtus.get(m.getName())
        if r is None:
            fail(f"muscle {m.getName()} is not a synmove MTU")
        if m.getGeometryPath().getWrapSet().getSize() > 0 or r["path"] != "via points":
            skipped.append(m.getName())
            print(f"skipped {m.getName()}: its path has a wrap element")
            continue
        length = m.getLength(state)
        d = abs(length - r["l_mtu_neutral_m"])
        worst_len = max(worst_len, d)
        if d > TOL_M:
            fail(f"muscle {m.getName()}: path length {length} m at neutral, synmove l_MTU "
                 f"{r['l_mtu_neutral_m']} m")
        compared += 1
    if compared == 0:
        fail("no muscle path was compared")
    print(f"{compared} muscle path lengths at neutral agree with l_MTU (within {worst_len:.1e} m)"
          + (f"; skipped {len(skipped)} with wrap elements: {', '.join(skipped)}" if skipped else ""))

    # The whole-body COM at three postures of the motion file against the trace's COM.
    table = osim.TimeSeriesTable(str(mot_path))
    in_degrees = table.getTableMetaDataAsString("inDegrees") == "yes"
    labels = list(table.getColumnLabels())
    if labels != want:
        fail(f".mot columns {labels}, synmove's coordinates {want}")
    tnames, trace = read_trace(run_dir / "trace.csv")
    if table.getNumRows() != len(trace):
        fail(f".mot has {table.getNumRows()} rows, the trace {len(trace)}")
    cx, cy, cz = (tnames.index(f"com.{a}") for a in "xyz")
    times = table.getIndependentColumn()
    n = table.getNumRows()
    worst_com = 0.0
    for row in sorted({0, n // 2, n - 1}):
        values = table.getRowAtIndex(row)
        for k, label in enumerate(labels):
            c = coords.get(label)
            v = values[k]
            if in_degrees and c.getMotionType() == osim.Coordinate.Rotational:
                v = math.radians(v)
            c.setValue(state, v, False)
        model.realizePosition(state)
        com = vec(model.calcMassCenterPosition(state))
        t = times[row]
        if abs(t - trace[row][0]) > 1e-12:
            fail(f".mot row {row} at t = {t} s, the trace's at {trace[row][0]} s")
        want_com = [trace[row][cx], trace[row][cy], trace[row][cz]]
        d = max(abs(a - b) for a, b in zip(com, want_com))
        worst_com = max(worst_com, d)
        if d > TOL_M:
            fail(f"t = {t} s: OpenSim's COM {com}, synmove's {want_com}")
        print(f"t = {t:6.3f} s: COM ({com[0]:+.6f}, {com[1]:+.6f}, {com[2]:.6f}) m, "
              f"synmove's within {d:.1e} m")

    # The MTU storage reads back.
    sto = osim.TimeSeriesTable(str(sto_path))
    if sto.getNumColumns() != 2 * len(ref_mtus) or sto.getNumRows() != len(trace):
        fail(f"mtu.sto has {sto.getNumColumns()} columns and {sto.getNumRows()} rows, expected "
             f"{2 * len(ref_mtus)} and {len(trace)}")
    print(f"OpenSim check passed: COM at 3 postures within {worst_com:.1e} m (tolerance {TOL_M} m)")


if __name__ == "__main__":
    main()
