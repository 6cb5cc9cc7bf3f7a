"""PNG plots of a benchmark run: op counts, per-call times and build stages against N."""

from __future__ import annotations

from pathlib import Path

FORMULATIONS = ("gibbs-appell", "newton-euler", "gibbs-appell-4x4")
SHORT = {"gibbs-appell": "GA-3x3", "newton-euler": "NE", "gibbs-appell-4x4": "GA-4x4"}
STYLE = {"gibbs-appell": ("tab:blue", "o"), "newton-euler": ("tab:orange", "s"), "gibbs-appell-4x4": ("tab:green", "^")}


def _ok(results, suite):
    return [r for r in results.get(suite, {}).get("rows", []) if r.get("status") == "ok"
            and r.get("model", "chain") == "chain"]


def plot_all(results: dict, out: Path) -> dict:
    """Write the plots that the run has data for; ``{name: path}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = {}
    rigid, flex, pydy = _ok(results, "rigid"), _ok(results, "flexible"), _ok(results, "pydy")

    if rigid or flex:
        fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), squeeze=False)
        for i, (suite, rows) in enumerate((("rigid", rigid), ("flexible (Euler–Bernoulli RP)", flex))):
            for j, (fn, title) in enumerate((("inverse_dynamics", "inverse dynamics"), ("mass_matrix", "mass matrix"),
                                             ("rhs", "forward dynamics (rhs)"))):
                ax = axes[i][j]
                for f in FORMULATIONS:
                    fr = sorted((r for r in rows if r["formulation"] == f), key=lambda r: r["N"])
                    if fr:
                        c, m = STYLE[f]
                        ax.plot([r["N"] for r in fr], [r["ops"][fn]["total"] for r in fr], marker=m, color=c,
                                label=SHORT[f])
                if i == 0 and fn == "mass_matrix" and pydy:
                    ax.plot([r["N"] for r in pydy], [r["ops"]["mass_matrix+forcing"]["total"] for r in pydy],
                            marker="x", color="tab:red", ls="--", label="PyDy M+f (Kane)")
                if i == 0 and fn == "inverse_dynamics" and "rx90" in results:
                    rx = [r for r in results["rx90"]["rows"] if r.get("status") == "ok" and r["constant_offsets"]]
                    for r in rx:
                        o = r["ops"]["inverse_dynamics"]
                        ax.plot([6], [o["mul"] + o["add"]], marker="*", ms=11, ls="none", color=STYLE[r["formulation"]][0],
                                label=f"RX-90 {SHORT[r['formulation']]} (mul+add)")
                    os_ = results["rx90"].get("opensymoro", {"mul": 378, "add": 329})
                    ax.plot([6], [os_["mul"] + os_["add"]], marker="*", ms=11, ls="none", color="k",
                            label=f"RX-90 OpenSYMORO ({os_['mul']} + {os_['add']})")
                ax.set_title(f"{suite}: {title}", fontsize=10)
                ax.set_xlabel("N (links)")
                ax.set_ylabel("operations (add+mul+div+call)")
                ax.grid(alpha=0.3)
                if ax.lines:
                    ax.legend(fontsize=8)
        fig.tight_layout()
        paths["ops_plot"] = out / "ops_vs_N.png"
        fig.savefig(paths["ops_plot"], dpi=110)
        plt.close(fig)

    timed = [r for r in rigid if "rhs_us" in r]
    compiled_rigid = [r for r in rigid if r.get("compile_s") is not None]
    if timed or pydy:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), squeeze=False)
        ax = axes[0][0]
        for f in FORMULATIONS:
            fr = sorted((r for r in timed if r["formulation"] == f and r["N"] <= 8), key=lambda r: r["N"])
            if fr:
                c, m = STYLE[f]
                ax.plot([r["N"] for r in fr], [r["rhs_us"] for r in fr], marker=m, color=c, label=f"appell {SHORT[f]}")
        ga = sorted((r for r in timed if r["formulation"] == "gibbs-appell" and r["N"] <= 8), key=lambda r: r["N"])
        if ga:
            ax.plot([r["N"] for r in ga], [r["aba_us"] for r in ga], marker="D", color="k", label="Pinocchio aba")
            if "lambdify_rhs_us" in ga[0]:
                ax.plot([r["N"] for r in ga], [r["lambdify_rhs_us"] for r in ga], marker=".", color="grey", ls=":",
                        label="sympy lambdify + solve")
        if pydy:
            ax.plot([r["N"] for r in pydy], [r["pydy_rhs_us"] for r in pydy], marker="x", color="tab:red", ls="--",
                    label="PyDy Cython rhs")
        ax.set_title("rigid chains: forward dynamics per call (from Python)", fontsize=10)
        ax2 = axes[0][1]
        for f in FORMULATIONS:
            fr = sorted((r for r in timed if r["formulation"] == f and r["N"] <= 8), key=lambda r: r["N"])
            if fr:
                c, m = STYLE[f]
                ax2.plot([r["N"] for r in fr], [r["id_us"] for r in fr], marker=m, color=c,
                         label=f"appell {SHORT[f]} (model.inverse_dynamics)")
        if ga:
            ax2.plot([r["N"] for r in ga], [r["id_ext_us"] for r in ga], marker="o", color="tab:blue", ls="--",
                     mfc="none", label="appell GA-3x3, compiled ID called directly")
            ax2.plot([r["N"] for r in ga], [r["rnea_us"] for r in ga], marker="D", color="k", label="Pinocchio rnea")
        ax2.set_title("rigid chains: inverse dynamics per call (from Python)", fontsize=10)
        for a in (ax, ax2):
            a.set_yscale("log")
            a.set_xlabel("N (links)")
            a.set_ylabel("µs per call")
            a.grid(alpha=0.3, which="both")
            if a.lines:
                a.legend(fontsize=8)
        fig.tight_layout()
        paths["us_plot"] = out / "us_vs_N.png"
        fig.savefig(paths["us_plot"], dpi=110)
        plt.close(fig)

    compiled_flex = [r for r in flex if r.get("compile_s") is not None]
    if compiled_rigid or compiled_flex:
        fig, axes = plt.subplots(1, 2, figsize=(13, 4.5), squeeze=False)
        for ax, rows, title in ((axes[0][0], compiled_rigid, "rigid chains"),
                                (axes[0][1], compiled_flex, "flexible chains (compiled sizes)")):
            fs = [f for f in FORMULATIONS if any(r["formulation"] == f for r in rows)]
            width = 0.8 / max(len(fs), 1)
            for k, f in enumerate(fs):
                fr = sorted((r for r in rows if r["formulation"] == f), key=lambda r: r["N"])
                xs = [r["N"] - 0.4 + width * (k + 0.5) for r in fr]
                d = [r["derive_s"] for r in fr]
                e = [r["emit_s"] for r in fr]
                c = [r["compile_s"] or 0.0 for r in fr]
                color = STYLE[f][0]
                ax.bar(xs, d, width, color=color, alpha=1.0, label=f"{SHORT[f]} derive")
                ax.bar(xs, e, width, bottom=d, color=color, alpha=0.6, label=f"{SHORT[f]} emit")
                ax.bar(xs, c, width, bottom=[a + b for a, b in zip(d, e)], color=color, alpha=0.3, hatch="//",
                       label=f"{SHORT[f]} compile")
            ax.set_title(f"{title}: derive / emit / compile", fontsize=10)
            ax.set_xlabel("N (links)")
            ax.set_ylabel("seconds")
            ax.grid(alpha=0.3, axis="y")
            if rows:
                ax.legend(fontsize=7, ncol=max(len(fs), 1))
        fig.tight_layout()
        paths["build_plot"] = out / "build_time.png"
        fig.savefig(paths["build_plot"], dpi=110)
        plt.close(fig)
    return paths
