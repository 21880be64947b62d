#!/usr/bin/env python3
"""Per-axis 1-sigma check of an evaluation: for each detection group of `pallet eval`'s
frames.csv, the share of found frames whose error on each axis (x, y, z, yaw) lies within 1 and
2 times the reported 1-sigma. The evaluation's summary pools the axes; this shows which one is
too confident or too cautious.

usage: scripts/sigma_coverage.py OUT_DIR [OUT_DIR ...] [--group NAME]
"""
import csv
import sys


def main(argv):
    dirs, group = [], None
    args = iter(argv)
    for a in args:
        if a == "--group":
            group = next(args, None)
        elif a in ("-h", "--help"):
            print(__doc__)
            return 0
        else:
            dirs.append(a)
    if not dirs:
        print(__doc__, file=sys.stderr)
        return 2
    axes = [("x", "error_x_mm", "sigma_x_mm"), ("y", "error_y_mm", "sigma_y_mm"),
            ("z", "error_z_mm", "sigma_z_mm"), ("yaw", "error_yaw_deg", "sigma_yaw_deg")]
    for d in dirs:
        try:
            rows = list(csv.DictReader(open(d.rstrip("/") + "/frames.csv")))
        except OSError as e:
            print(f"sigma_coverage: {e}", file=sys.stderr)
            return 1
        groups = sorted({r["group"] for r in rows if r["status"] == "found"})
        for g in groups:
            if group is not None and g != group:
                continue
            found = [r for r in rows if r["group"] == g and r["status"] == "found"]
            parts = []
            for name, error, sigma in axes:
                ratios = []
                for r in found:
                    try:
                        s = float(r[sigma])
                        if s > 0:
                            ratios.append(abs(float(r[error])) / s)
                    except (KeyError, ValueError):
                        pass
                if ratios:
                    one = 100.0 * sum(v < 1 for v in ratios) / len(ratios)
                    two = 100.0 * sum(v < 2 for v in ratios) / len(ratios)
                    parts.append(f"{name} {one:.1f}% / {two:.1f}%")
            print(f"{d} {g} ({len(found)} found; within 1 / 2 sigma): " + ", ".join(parts))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
