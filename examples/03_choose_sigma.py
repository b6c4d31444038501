"""Tutorial 3: choosing sigma (alpha = sigma^2, beta = sigma^3) with the gain design.

On the paper's graph with Chua's agents (exact Lipschitz constants, the corrected formulas of
Theorem 1): the admissible gains, the smallest one, the one that maximises the certified rate
``pi`` of a logarithmic quantizer, the one that minimises the uniform radius; what an
infeasible design says; and a check of the chosen gain against Theorem 1 and a simulation.

Run: ``python examples/03_choose_sigma.py [--out DIR]`` (writes nothing).
"""

from __future__ import annotations

from _common import out_dir, result

from edgeagree.cli import main as edgeagree_cli
from edgeagree.metrics import decay_rate
from edgeagree.models import chua_lipschitz
from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate
from edgeagree.theory import analyze_scenario, design_gain


def main():
    out_dir(__doc__.splitlines()[0])
    sc = load_scenario("paper-logarithmic")
    es = sc.edge_space()
    xi = (chua_lipschitz().xi1, chua_lipschitz().xi2)  # exact: (0, 0.0206765)
    print(f"Chua's Lipschitz constants xi = ({xi[0]}, {xi[1]:.7f})")

    smallest = design_gain(es, xi, n=3)  # objective="smallest_sigma", variant="corrected"
    lo, hi = smallest.admissible_interval
    print(f"sigma_min = sqrt(lambda_max(H)/2 + 1) = {smallest.sigma_min:.4f}")
    print(f"admissible sigma: ({lo:.4f}, {hi:.3f}); the paper uses 1.64")
    result("admissible", (round(lo, 4), round(hi, 3)))

    delta_l = sc.make_quantizer().rel_bound  # exact relative bound of the quantizer
    best_pi = design_gain(es, xi, n=3, objective="max_pi", delta_l=delta_l)
    print(
        f"max pi for delta_l = {delta_l:.5f}: sigma = {best_pi.sigma:.4f}, pi = {best_pi.value:.4f}"
    )
    result("max_pi_sigma", round(best_pi.sigma, 3))

    best_r = design_gain(es, xi, n=3, objective="min_radius", delta_u=0.5)
    print(
        f"min uniform radius for delta_u = 0.5: sigma = {best_r.sigma:.4f}, r = {best_r.value:.2f}"
    )
    result("min_radius_sigma", round(best_r.sigma, 3))

    bad = design_gain(es, (0.0, 0.2), n=3)
    print(f"\nxi_2 = 0.2: feasible={bad.feasible}, failing {bad.failing!r}\n  {bad.advice}")
    result("infeasible_max_xi", round(bad.max_xi, 5))

    print("\nCheck the chosen gain against Theorem 1 and a simulation:")
    rates = {}
    for sigma in (1.64, best_pi.sigma):
        an = analyze_scenario(sc, {"protocol.sigma": sigma})
        res = simulate(sc, sigma=sigma, t_end=40.0)
        t, zT = res["time"].values, res["z_T_norm"].values
        rates[sigma] = float(decay_rate(t, zT))
        print(
            f"  sigma = {sigma:.4f}: certified pi = {an.corrected.pi:.4f}, certified decay "
            f"rate {an.corrected.decay_rate:.4f}, measured decay rate of |z_T| {rates[sigma]:.4f}"
        )
    result("measured_rate_paper_sigma", rates[1.64])
    result("measured_rate_designed_sigma", rates[best_pi.sigma])

    print("\n$ edgeagree design paper-logarithmic")
    result("cli_status", edgeagree_cli(["design", "paper-logarithmic"]))


if __name__ == "__main__":
    main()
