"""splatwear.sim: XPBD cloth of layered garments colliding with body capsules (paper §3.4).

Design notes: docs/cloth.md. Host-side model: :mod:`splatwear.sim.model`; kernels: :mod:`splatwear.sim.kernels`; numpy twins:
:mod:`splatwear.sim.reference`.
"""

from splatwear.sim.prepare import ClothMaterial
from splatwear.sim.model import ClothModel
from splatwear.sim.solver import ClothSolver, SimulationWarning

__all__ = ["ClothSolver", "ClothModel", "ClothMaterial", "SimulationWarning"]
