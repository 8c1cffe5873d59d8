#!/usr/bin/python3
"""Chart of bench/export_fit.sh's CSV: relative RMSE against Eq. 3 of each export target, per material
(texel classes averaged by their share of the texels).

Usage: /usr/bin/python3 bench/plot_export_fit.py [bench/results/export_fit.csv] [docs/charts/export_fit.png]
"""
import csv
import sys
from collections import OrderedDict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TARGETS = (("gltf_core", "glTF core (isotropic GGX)"),
           ("gltf_khr", "glTF + KHR_materials_anisotropy / standard_surface"),
           ("mtlx_lossless", "MaterialX --lossless (one GGX per map)"))


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "bench/results/export_fit.csv"
    dst = sys.argv[2] if len(sys.argv) > 2 else "docs/charts/export_fit.png"
    per = OrderedDict()
    for r in csv.DictReader(open(src)):
        m = per.setdefault(r["material"], {t: 0.0 for t, _ in TARGETS} | {"share": 0.0})
        s = float(r["share"])
        m["share"] += s
        for t, _ in TARGETS:
            m[t] += s * float(r[t])
    names = sorted(per)
    fig, ax = plt.subplots(figsize=(9, 0.32 * len(names) + 1.8))
    h = 0.27
    for i, (t, label) in enumerate(TARGETS):
        vals = [per[n][t] / max(per[n]["share"], 1e-9) for n in names]
        ax.barh([y + (i - 1) * h for y in range(len(names))], vals, height=h, label=label)
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("relative RMSE of the cosine-weighted specular term vs Eq. 3 (0 = exact)")
    ax.set_title("What each export target loses (8^2 x 8^2 light/view directions, share-weighted classes)")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(dst, dpi=110)
    print("wrote", dst)


if __name__ == "__main__":
    main()
