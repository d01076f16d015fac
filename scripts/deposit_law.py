#!/usr/bin/env python3
"""The deposits of finished axisymmetric collapse runs against a (docs/collapse_study.md, study 26): each
run's mean thickness a r0/(1 + runout)^2 and final height against what Lube's and Lajeunesse's laws give,
as a table on stdout and a PNG.

    .venv/bin/python scripts/deposit_law.py OUT.png RUN_DIR [RUN_DIR ...]
"""

import json
import sys
from pathlib import Path

from fem_granular.scenes.collapse.deposit import mean_thickness
from fem_granular.scenes.collapse.report import deposit_law_plot, laws


def main(png, runs):
    points = []
    for run in runs:
        s = json.loads((Path(run) / "summary.json").read_text())
        if s["geometry"] != "axisymmetric":
            raise SystemExit(f"{run}: a {s['geometry']} run; the laws here are axisymmetric")
        points.append((s["aspect_ratio"], s["runout"], s["final_height"]))
    points.sort()
    print("| a | runout | mean h/r0 | Lube's | ratio | h_inf/r0 | Lube 0.88 a^1/6 | Lajeunesse |")
    print("|---|---|---|---|---|---|---|---|")
    for a, runout, height in points:
        law = laws(a)
        m, m_lube = mean_thickness(a, runout), law["mean_thickness_lube"]
        print(f"| {a:g} | {runout:.3f} | {m:.3f} | {m_lube:.3f} | {m / m_lube:.2f} | {height:.3f} | "
              f"{law['final_height_lube']:.2f} | {law['final_height_lajeunesse']:.2f} |")
    deposit_law_plot(png, points, "the deposits against a: 2D mu(I), markers, the seed's grains (r0/d = 17.5)")


if __name__ == "__main__":
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    main(sys.argv[1], sys.argv[2:])
