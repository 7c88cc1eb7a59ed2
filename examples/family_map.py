#!/usr/bin/python3
"""Draw the phi-gamma family map of a traced catalogue (docs/python.md).

    jamfam enumerate --n 6 --gamma 0:0.5:0.05 --seeds 0:200 -c n6.sqlite
    jamfam trace n6.sqlite            # (or jamfam explore n6.sqlite: the closed graph)
    PYTHONPATH=build/python /usr/bin/python3 examples/family_map.py n6.sqlite -o family_map.png

Each family is drawn over one period of gamma (its canonical frame, shifted into [0, 1)); its
catalogued packings are dots; families found from a vertex by `explore` are drawn in a second
colour.
"""
import argparse
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jamfam  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("catalogue")
    ap.add_argument("-o", "--output", default="family_map.png")
    a = ap.parse_args(argv)
    with jamfam.Catalogue(a.catalogue) as cat:
        fams = cat.families()
        packings = cat.packings()
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for f in fams:
            pts = cat.points(f["family_id"])
            seeded = f["origin_family_id"] == 0
            for shift in (0.0, -1.0):  # a family crossing gamma = 1 is drawn in both windows
                g = pts["gamma"] + shift
                if g.max() < 0 or g.min() > 1:
                    continue
                ax.plot(g, pts["phi"], lw=0.8, color="C0" if seeded else "C3", alpha=0.8)
        ax.plot(np.mod(packings["gamma"], 1.0), packings["phi"], ".", ms=3, color="k", label="catalogued packings")
        ax.plot([], [], color="C0", label="seeded families")
        ax.plot([], [], color="C3", label="families found from vertices")
        ax.set_xlim(0, 1)
        ax.set_xlabel(r"$\gamma$")
        ax.set_ylabel(r"$\phi_J$")
        ax.set_title(f"N = {cat.n}: {len(fams)} families, {len(packings)} distinct packings")
        ax.legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        fig.savefig(a.output, dpi=150)
    print(f"{a.output}: {len(fams)} families")
    return 0


if __name__ == "__main__":
    sys.exit(main())
