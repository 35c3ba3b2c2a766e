"""splatwear.sim: XPBD cloth of layered garments colliding with body capsules (paper §3.4).

Design notes: docs/cloth.md. Kernels: :mod:`splatwear.sim.kernels`; numpy twins:
:mod:`splatwear.sim.reference`.
"""

from splatwear.sim.prepare import ClothMaterial
from splatwear.sim.solver import ClothSolver, SimulationWarning
from splatwear.sim.synthetic import CapsuleSet

__all__ = ["ClothSolver", "ClothMaterial", "SimulationWarning", "CapsuleSet"]
