"""Score a full-size video build like `bench capture --videos` rows: Chamfer as worn vs the truth mesh,
10 s walk rollbacks, PSNR, masks IoU of the prepared dataset. Usage: score_video.py GARMENT CLIP DATASET [name]"""
import json, sys
from pathlib import Path
from splatwear.bench.capture import CaptureBenchOptions, _row, _truth_mesh, _clip_phone
from splatwear.bench.capture_prepare import score_against_truth
from splatwear.bench.sim import _walk_joints
from splatwear.body import Body
from splatwear.config import Config
from splatwear.garment import load_garment
garment, clip, dataset = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
report = json.loads((garment / "capture.json").read_text())
config, options = Config(), CaptureBenchOptions()
body = Body(config.body)
joints = _walk_joints(body, int(round(options.seconds / config.sim.dt)), config)
row = _row(sys.argv[4] if len(sys.argv) > 4 else garment.name, "tee", load_garment(garment), _truth_mesh(clip), report, None,
           report["minutes"], body, joints, config, options, phone="")
prep = json.loads((dataset / "prepare.json").read_text())
masks = score_against_truth(dataset, clip)["mask_iou"]
row |= {"masks": prep["masks"]["method"], "registered": prep["sfm"]["registered"], "frames_prepared": prep["sfm"]["total"],
        "mask_iou_mean": round(masks["mean"], 4), "mask_iou_min": round(masks["min"], 4), "view_size": report.get("view_size"),
        "world": {k: report["stages"]["world"].get(k) for k in ("scale", "tilt_deg", "trimmed_rms_m")}}
print(json.dumps(row, indent=1))
