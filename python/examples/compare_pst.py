"""An ensemble histogram of u_x against the exact marginal of P_st (d = 2), drawn with matplotlib
when it is installed (out/compare_pst.png), else printed as a table.

    python python/examples/compare_pst.py
"""

import os

import numpy as np

import granvdf

summary, h = granvdf.langevin.run(dim=2, gamma=1.0, noise=1.0, dt=0.01, particles=200_000,
                                  steps=2_000, seed=1)
print(f"flatness {summary['flatness']:.4f} ± {summary['flatness_err']:.4f} "
      f"(exact {summary['flatness_exact']}), <u_x^2> {summary['var_component']:.4f} ± "
      f"{summary['var_component_err']:.4f} (exact {summary['var_component_exact']}), "
      f"{summary['particle_steps_per_second']:.3g} particle-steps/s")
u = np.linspace(-12, 12, 1201)
exact = granvdf.exact.component_pdf(u, dim=2)
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    for x, d, e in zip(h["component_x"][::10], h["component_density"][::10],
                       h["component_exact"][::10]):
        print(f"{x:8.3f} {d:12.5e} {e:12.5e}")
else:
    fig, ax = plt.subplots(figsize=(6, 4))
    keep = h["component_count"] > 0
    ax.semilogy(h["component_x"][keep], h["component_density"][keep], ".", label="ensemble")
    ax.semilogy(u, exact, "-", label=r"$(a^2/\pi)|u|K_1(a|u|)$")
    ax.set_xlabel(r"$u_x$ (D/$\gamma$)")
    ax.set_ylabel("density")
    ax.legend()
    fig.tight_layout()
    os.makedirs("out", exist_ok=True)
    fig.savefig(os.path.join("out", "compare_pst.png"), dpi=120)
    print("wrote out/compare_pst.png")
