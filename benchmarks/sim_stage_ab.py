"""Median sim-stage ms (Session.step(render=False), serial) of B+P+S+T for the code on sys.path.

Alternate two checkouts in one stretch of time (the machine's speed drifts):
    PYTHONPATH=/path/to/old python benchmarks/sim_stage_ab.py old
    PYTHONPATH=/path/to/new python benchmarks/sim_stage_ab.py new
(argument 2: steps, default 160; the first 20 are not timed). BENCHMARKS.md quotes its output."""
import statistics
import sys

import splatwear
from splatwear.config import Config
from splatwear.body import Body
from splatwear.core import torch_threads
from splatwear.garment import load_garment, sample_wardrobe
from splatwear.tryon.session import Session
cfg = Config()
cfg.session.pipeline = False
body = Body(cfg.body)
w = sample_wardrobe("cpu", cfg.garment, cfg.body)
gs = [load_garment(w[n], cfg.garment) for n in ["singlet", "jeans", "pigeons", "bad_books"]]
s = Session(body, gs, "walk", cfg, "cpu")
ms = []
with torch_threads(cfg.session.torch_threads):
    for k in range(int(sys.argv[2]) if len(sys.argv) > 2 else 160):
        f = s.step(render=False)
        if k >= 20:
            ms.append(f.timings["sim"])
ms.sort()
print(sys.argv[1], splatwear.__file__.split("/splatwear/")[0], f"sim median {statistics.median(ms):.2f} ms p10 {ms[len(ms)//10]:.2f} p90 {ms[9*len(ms)//10]:.2f}")
