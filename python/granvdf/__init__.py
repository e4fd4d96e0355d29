"""granvdf from Python: Coulomb-friction Langevin ensembles, their exact stationary results, the
velocity-space Fokker-Planck solver, DEM runs of the vibrated quasi-2D bed, and D(T) fits.

    import granvdf
    s, h = granvdf.langevin.run(dim=2, particles=100_000, steps=2_000)
    s["flatness"], s["flatness_exact"]          # 5.0 +- err against 5
    granvdf.exact.component_pdf(h["component_x"], dim=2)

Every summary is a dict with the keys of the CLI's summary.json; arrays are numpy arrays.
Bad input raises granvdf.GranvdfError (a ValueError) naming the field and its allowed range.
"""

from ._granvdf import GranvdfError
from . import dem, exact, fit, fp, infer, langevin

__all__ = ["GranvdfError", "dem", "exact", "fit", "fp", "infer", "langevin"]
__version__ = "0.1.0"
