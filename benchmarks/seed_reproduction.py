"""The numbers behind docs/seed-reproduction.md: the seed's statements, measured.

Run from a checkout: ``python benchmarks/seed_reproduction.py`` (figures: ``pneumo run
paper --plot docs/img/paper`` and likewise for the variants in examples/seed).
"""

from __future__ import annotations

from pathlib import Path

import pneumo

SEED = Path(__file__).resolve().parents[1] / "examples" / "seed"
RUNS = ("paper", "paper_fixed", "paper_seed_law", "paper_buffer", "paper_bottle")


def main() -> None:
    print("| scenario | t_extend [ms] | t_retract [ms] | max pA / max pB in the extension "
          "[bar abs] | pB/pA | lowest regulator outlet [bar abs] | air per cycle [NL] | "
          "impact speed ext. [m/s] |")
    print("|---|---|---|---|---|---|---|---|")
    for name in RUNS:
        result = pneumo.load(name if name == "paper" else SEED / f"{name}.toml").run()
        m = result.metrics()
        w = result.t <= m["t_extend"]
        pA = result["cylinder.A.p"][w].max()
        pB = result["cylinder.B.p"][w].max()
        print(f"| {name} | {m['t_extend'] * 1e3:.0f} | {m['t_retract'] * 1e3:.0f} | "
              f"{pA / 1e5:.2f} / {pB / 1e5:.2f} | {pB / pA:.2f} | "
              f"{m['p_regulator_min'] / 1e5:.2f} | {m['air_nl_per_cycle']:.1f} | "
              f"{m['v_impact_extended']:.2f} |")


if __name__ == "__main__":
    main()
