"""Sim-stage ms of B+P+S+T (Session.step(render=False), serial), two variants alternated every 10
frames in one run (the machine's speed drifts; the first 2 frames after each switch are not timed):

    python benchmarks/sim_stage_interleaved.py beside        # the body's skinning beside the cloth substeps
                                                            # (ClothSolver.step(beside=)) or after them
    python benchmarks/sim_stage_interleaved.py share 0.7 0.9 # two sessions, sim.layer_query_second_share each

BENCHMARKS.md and docs/cloth.md quote its output."""
import statistics
import sys

from splatwear.body import Body
from splatwear.config import Config
from splatwear.core import torch_threads
from splatwear.garment import load_garment, sample_wardrobe
from splatwear.sim import ClothSolver
from splatwear.tryon.session import Session

OUTFIT = ["singlet", "jeans", "pigeons", "bad_books"]
beside_on = {"now": True}
solver_step = ClothSolver.step


def step(self, joints_start, joints_end, beside=None):
    if beside_on["now"] or beside is None:
        return solver_step(self, joints_start, joints_end, beside=beside)
    positions = solver_step(self, joints_start, joints_end)
    beside()
    return positions


ClothSolver.step = step
cfg = Config()
cfg.session.pipeline = False
body = Body(cfg.body)
wardrobe = sample_wardrobe("cpu", cfg.garment, cfg.body)
garments = [load_garment(wardrobe[n], cfg.garment) for n in OUTFIT]
if sys.argv[1:2] == ["share"]:
    variants = {}
    for share in sys.argv[2:4]:
        c = Config()
        c.session.pipeline = False
        c.sim.layer_query_second_share = float(share)
        variants[f"share {share}"] = (Session(body, garments, "walk", c, "cpu"), True)
else:
    session = Session(body, garments, "walk", cfg, "cpu")
    variants = {f"share {cfg.sim.layer_query_second_share}, skinning beside": (session, True),
                f"share {cfg.sim.layer_query_second_share}, skinning after": (session, False)}
ms = {name: [] for name in variants}
names = list(variants)
with torch_threads(cfg.session.torch_threads):
    for k in range(620):
        name = names[(k // 10) % 2]
        session, beside_on["now"] = variants[name]
        frame = session.step(render=False)
        if k >= 20 and k % 10 >= 2:
            ms[name].append(frame.timings["sim"])
for name, values in ms.items():
    values.sort()
    print(f"{name}: sim median {statistics.median(values):.2f} ms p10 {values[len(values) // 10]:.2f} "
          f"p90 {values[9 * len(values) // 10]:.2f} (n {len(values)})")
