"""Tutorial 2: your own agent model, its Lipschitz constant, and when there is none.

Puts two user models of ``examples/my_agents.py`` into the paper's scenario (logarithmic
quantizer), estimates their Lipschitz constants, asks Theorem 1 for a certificate, and
simulates them:

* ``my_agents:pendulum`` (``f = -g sin x - c v``) is globally Lipschitz; the sampled estimate
  approaches the exact ``(g, c)`` from below, but an estimate (a lower bound) proves nothing, so
  the certificate fails ``xi_is_a_bound`` until the exact constants are given as
  ``agents.lipschitz``; then it holds;
* ``my_agents:cubic`` (``f = -k v^3``) is not: the estimate grows with the size of the
  sampling box, so there is no constant for the theorem, which certifies nothing, although the
  simulation still agrees.

Run: ``python examples/02_own_model.py [--out DIR]`` (writes nothing but the scenario TOML).
"""

from __future__ import annotations

import numpy as np
from _common import out_dir, result

from edgeagree.models import resolve_model
from edgeagree.scenario import load_scenario
from edgeagree.simulation import simulate
from edgeagree.theory import analyze_scenario

SCENARIO = """\
name = "pendulums"

[graph]
edges = [[1, 2], [2, 3], [3, 4], [3, 5], [5, 1]]
weights = [0.12, 0.24, 0.44, 0.43, 0.09]

[agents]
dim = 3
model = "my_agents:pendulum"      # module:function, the module importable
params = { g = 0.02, c = 0.01 }   # passed to f as keywords

[protocol]
sigma = 1.64

[quantizer]
kind = "logarithmic"
delta = 0.01

[simulation]
t_end = 60.0
dt = 0.01
"""


def box_estimate(model, half_width, samples=4000, seed=0):
    """Largest sampled ``|f(x, v) - f(x, w)| / |v - w|`` with ``v, w`` in a box."""
    rng = np.random.default_rng(seed)
    x = np.zeros((samples, model.dim))
    v = rng.uniform(-half_width, half_width, (samples, model.dim))
    w = np.clip(v + 1e-3 * rng.normal(size=v.shape), -half_width, half_width)
    q = np.linalg.norm(model.f(x, v, 0.0) - model.f(x, w, 0.0), axis=1)
    return float(np.max(q / np.linalg.norm(v - w, axis=1)))


def report(sc, label):
    model = sc.model()
    info = model.lipschitz()  # seeded difference quotients for user models (exact=False)
    print(f"\n{label}: {sc.agents.model} {dict(sc.agents.params)}")
    print(f"  estimated xi = ({info.xi1:.5f}, {info.xi2:.5f}), exact={info.exact}: {info.method}")
    an = analyze_scenario(sc)
    for cert in (an.printed, an.corrected):
        print(
            f"  Theorem 1 ({cert.variant}): margin {cert.stability_margin:.4f}, "
            f"certified={cert.feasible}, failing={[c.name for c in cert.failing]}"
        )
    res = simulate(sc)
    z = res["z_norm"].values
    print(f"  simulated |z|: {z[0]:.3f} at t = 0 -> {z[-1]:.3e} at t = {sc.simulation.t_end}")
    return info, an, z


def main():
    out = out_dir(__doc__.splitlines()[0])
    path = out / "pendulums.toml"
    path.write_text(SCENARIO)
    sc = load_scenario(path)
    info, an, z = report(sc, "globally Lipschitz")
    result("pendulum_xi", (round(info.xi1, 4), round(info.xi2, 4)))
    result("pendulum_estimate_certified", an.corrected.feasible)
    result("pendulum_final_z", float(z[-1]))

    # The exact constants (g, c) = (0.02, 0.01) are known: give them, and the theorem certifies.
    proven = sc.with_overrides({"agents.lipschitz": [0.02, 0.01]})
    an = analyze_scenario(proven)
    print(f"\nwith agents.lipschitz = [0.02, 0.01]: certified={an.corrected.feasible}")
    result("pendulum_certified", an.corrected.feasible)

    cubic = sc.with_overrides({"agents.model": "my_agents:cubic", "agents.params": {"k": 0.05}})
    info, an, z = report(cubic, "not globally Lipschitz")
    result("cubic_certified", an.corrected.feasible)
    result("cubic_final_z", float(z[-1]))

    print("\nThe estimate of xi_2 for f = -k v^3 grows with the sampling box (about 3 k s^2):")
    model = resolve_model("my_agents:cubic", {"k": 0.05}, 3)
    estimates = []
    for s in (0.5, 1.0, 2.0, 4.0, 8.0):
        estimates.append(box_estimate(model, s))
        print(f"  |v| <= {s:4}: xi_2 ~ {estimates[-1]:.4f}   (3 k s^2 = {3 * 0.05 * s * s:.4f})")
    result("cubic_box_estimates", [round(e, 3) for e in estimates])


if __name__ == "__main__":
    main()
