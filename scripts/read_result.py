#!/usr/bin/python3
"""Read a `dem run` result file (HDF5; layout in protocols/results_file.h).

From the shell:

    read_result.py RESULT.h5     # metadata, summary, tables with units, snapshot count

From Python (put scripts/ on sys.path, or copy this file):

    import read_result
    r = read_result.load("run.h5")
    r["series"]["shear"]["axial_strain"]   # numpy array, one value per row
    r["units"]["shear"]["axial_strain"]    # "-" (dimensionless)
    r["summary"]["peak_friction_angle"], r["summary_units"]["peak_friction_angle"]
    s = read_result.load_snapshot("run.h5", 0)
    s["position"]                          # (n, 3) m; also velocity, angular_velocity, radius, id
    s["contact_pairs"], s["contact_force"] # (m, 2) indices into the arrays above, (m, 3) N

A file whose writer did not finish (no `complete = 1`) is refused: its
contents cannot be trusted.
"""
import sys

try:
    import h5py
    import numpy as np  # noqa: F401  (h5py hands back numpy arrays)
except ImportError as e:
    sys.exit(f"read_result.py needs h5py and numpy ({e}); on Debian: apt-get install python3-h5py")

FORMAT = "dem-result"
FORMAT_VERSION = 1
RESERVED = {"format", "format_version", "complete"}
SNAPSHOT_ARRAYS = ("position", "velocity", "angular_velocity", "radius", "id", "contact_pairs", "contact_force")


class NotAResult(ValueError):
    """The file is not a complete dem result."""


def _text(value):
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def _open(path):
    """Opens path, checking it is a complete dem result of a version this reads."""
    f = h5py.File(path, "r")
    try:
        found = _text(f.attrs.get("format", ""))
        if found != FORMAT:
            raise NotAResult(f"{path}: not a dem result file (format {found!r})")
        version = int(f.attrs.get("format_version", -1))
        if version != FORMAT_VERSION:
            raise NotAResult(f"{path}: dem-result format_version {version}, this reads {FORMAT_VERSION}")
        if int(f.attrs.get("complete", 0)) != 1:
            raise NotAResult(f"{path}: incomplete dem result (no complete = 1): its writer was killed or failed")
    except BaseException:
        f.close()
        raise
    return f


def load(path):
    """Everything but the snapshots (which can be large: see load_snapshot).

    Returns a dict: meta {name: str}, case (str, TOML), series {table: {column: array}},
    units {table: {column: str}}, summary {name: float}, summary_units {name: str},
    snapshot_count (int).
    """
    with _open(path) as f:
        series = {t: {c: d[()] for c, d in g.items()} for t, g in f["series"].items()}
        return {
            "meta": {k: _text(v) for k, v in f.attrs.items() if k not in RESERVED and isinstance(v, (str, bytes))},
            "case": _text(f["case"][()]),
            "series": series,
            "units": {t: {c: _text(d.attrs["unit"]) for c, d in g.items()} for t, g in f["series"].items()},
            "summary": {k: float(d[()]) for k, d in f["summary"].items()},
            "summary_units": {k: _text(d.attrs["unit"]) for k, d in f["summary"].items()},
            "snapshot_count": len(f["snapshots"]),
        }


def load_snapshot(path, k):
    """Snapshot k (0 = first): a dict of its arrays plus step, time (s) and phase."""
    with _open(path) as f:
        snapshots = f["snapshots"]
        if not 0 <= k < len(snapshots):
            raise IndexError(f"{path}: has {len(snapshots)} snapshots, no snapshot {k}")
        g = snapshots[f"{k:05d}"]
        s = {name: g[name][()] for name in SNAPSHOT_ARRAYS}
        s.update(step=int(g.attrs["step"]), time=float(g.attrs["time"]), phase=_text(g.attrs["phase"]))
        return s


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__.split("\n\n")[0] + "\n\nusage: read_result.py RESULT.h5", file=sys.stderr)
        return 2
    path = argv[1]
    try:
        r = load(path)
    except NotAResult as e:
        print(f"read_result.py: {e}", file=sys.stderr)
        return 1
    except OSError as e:  # h5py's messages do not name the file
        print(f"read_result.py: {path}: {e}", file=sys.stderr)
        return 1
    print(path)
    print("metadata:")
    for name, value in r["meta"].items():
        print(f"  {name} = {value}")
    print(f"case: {len(r['case'].splitlines())} lines of TOML (load(path)['case'])")
    print("summary:")
    for name, value in r["summary"].items():
        print(f"  {name} = {value:.6g} {r['summary_units'][name]}")
    print("tables:")
    for table, columns in r["series"].items():
        rows = len(next(iter(columns.values()))) if columns else 0
        print(f"  {table}: {rows} rows")
        for column in columns:
            print(f"    {column} [{r['units'][table][column]}]")
    print(f"snapshots: {r['snapshot_count']}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
