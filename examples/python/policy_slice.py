"""Plot one slice of a horizontal table: the advisory for each intruder position (x, y) around the
ownship, at fixed relative headings, speeds, tau and previous advisory (the HorizontalCAS-style
policy plot). Writes a PNG.

    pip install ./python matplotlib
    python examples/python/policy_slice.py --out policy_slice.png                 # solves horizontal-quick
    python examples/python/policy_slice.py --table horizontal.casxq --psi-deg 0 90 180

The ownship is at the origin heading along +x (up in the plot's frame, as in HorizontalCAS's
figures: x is drawn vertically); y is positive to the ownship's left.
"""

from __future__ import annotations

import argparse
import os
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

import casx  # noqa: E402

# HorizontalCAS's palette: COC white, weak turns light, strong turns dark; left blue, right red.
COLORS = {"COC": "#ffffff", "WL": "#9ecae1", "WR": "#fcae91", "SL": "#2171b5", "SR": "#cb181d"}
FALLBACK = ["#bdbdbd", "#74c476", "#fd8d3c", "#9e9ac8", "#636363"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--table", help="a horizontal table (casx solve --logic horizontal); default: solve --preset")
    parser.add_argument("--preset", default="horizontal-quick", help="preset solved when --table is not given")
    parser.add_argument("--psi-deg", type=float, nargs="+", default=[0.0, 90.0, 180.0],
                        help="intruder heading relative to the ownship's, one panel each (deg, left positive)")
    parser.add_argument("--v-own", type=float, default=200.0, help="ownship speed (ft/s)")
    parser.add_argument("--v-int", type=float, default=185.0, help="intruder speed (ft/s)")
    parser.add_argument("--tau", type=float, default=0.0, help="time to vertical conflict (s); 0 = co-altitude")
    parser.add_argument("--prev", default="COC", help="previous advisory (name)")
    parser.add_argument("--extent-ft", type=float, default=20000.0, help="half-width of the plotted square (ft)")
    parser.add_argument("--points", type=int, default=300, help="grid points per side")
    parser.add_argument("--raw", action="store_true", help="the table alone, without its [online] settings")
    parser.add_argument("--out", default="policy_slice.png")
    args = parser.parse_args()

    if args.table:
        table = casx.Table(args.table)
    else:
        path = os.path.join(tempfile.gettempdir(), f"casx-{args.preset}-{casx.__version__}.casxq")
        if not os.path.exists(path):
            print(f"solving {args.preset} into {path} ...")
            casx.solve(args.preset, path).close()
        table = casx.Table(path)
    if table.info["kind"] != "horizontal":
        parser.error(f"{table.path} is a {table.info['kind']} table; this plot needs a horizontal one")
    if args.prev not in table.actions:
        parser.error(f"--prev {args.prev}: the table's actions are {', '.join(table.actions)}")

    # One (points x points) grid of intruder positions; x ahead, y to the left.
    side = np.linspace(-args.extent_ft, args.extent_ft, args.points)
    x, y = np.meshgrid(side, side, indexing="ij")
    r = np.hypot(x, y)
    theta = np.arctan2(y, x)
    prev = table.actions.index(args.prev)

    colors = [COLORS.get(a, FALLBACK[i % len(FALLBACK)]) for i, a in enumerate(table.actions)]
    cmap = ListedColormap(colors)
    fig, axes = plt.subplots(1, len(args.psi_deg), figsize=(4.2 * len(args.psi_deg), 4.6), squeeze=False)
    for ax, psi_deg in zip(axes[0], args.psi_deg):
        psi = np.deg2rad((psi_deg + 180.0) % 360.0 - 180.0)
        # The states, in table.columns order: r, theta, psi, v_own, v_int, tau, prev_adv.
        states = np.stack(
            [r, theta, np.full_like(r, psi), np.full_like(r, args.v_own), np.full_like(r, args.v_int),
             np.full_like(r, args.tau), np.full_like(r, prev)],
            axis=-1,
        )
        advisory = table.advisories(states, online=not args.raw)
        # Plot with x (ahead) upwards and y (left) to the left, as HorizontalCAS does.
        ax.imshow(advisory, origin="lower", cmap=cmap, vmin=-0.5, vmax=len(colors) - 0.5, interpolation="nearest",
                  extent=(-args.extent_ft, args.extent_ft, -args.extent_ft, args.extent_ft))
        ax.set_xlim(args.extent_ft, -args.extent_ft)
        ax.plot([0], [0], marker=(3, 0, 0), markersize=12, color="black")
        # The intruder's heading, drawn at a few positions.
        for px, py in [(0.6, 0.6), (-0.6, 0.6), (0.6, -0.6), (-0.6, -0.6)]:
            bx, by = px * args.extent_ft, py * args.extent_ft
            d = 0.12 * args.extent_ft
            ax.annotate("", xy=(by + d * np.sin(psi), bx + d * np.cos(psi)), xytext=(by, bx),
                        arrowprops=dict(arrowstyle="->", color="0.3"))
        ax.set_title(f"relative heading {psi_deg:g} deg")
        ax.set_xlabel("y (ft, left +)")
        ax.set_ylabel("x (ft, ahead)")
        ax.set_aspect("equal")
    handles = [Patch(facecolor=c, edgecolor="0.5", label=a) for a, c in zip(table.actions, colors)]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), frameon=False)
    fig.suptitle(
        f"{table.info['name']}: advisory by intruder position, v_own {args.v_own:g} ft/s, v_int {args.v_int:g} ft/s, "
        f"tau {args.tau:g} s, previous {args.prev}{' (raw table)' if args.raw else ''}",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.07, 1, 0.95))
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
