#!/usr/bin/env python3
"""Where the segmenter's vegetation errors are: boundary or interior, spill
beside a bush or a bush where there is none, by bush size; the vegetation IoU
if every outline error, or every recognition error, were put right; and, for every
class, the IoU of a prediction that is the truth made one pixel fatter or
thinner (4-neighbour dilation or erosion): how much of a class's IoU one
pixel of boundary costs at this label resolution.

    python3 -m venv venv && venv/bin/pip install numpy pillow scipy
    venv/bin/python bench/vegetation_errors.py target/release/doorstep data/aerial [MODEL_DIR]

Runs `doorstep segment` on every test image from 20-30 m (the camera's 512 px
frame, `*_full.png`, without `--height`, so that it is not rescaled: the same
pixels `eval segmenter` gives the network), then compares the labels with the
dataset's.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from PIL import Image
from scipy import ndimage

VEG = 3
CLASSES = 8
FOUR = ndimage.generate_binary_structure(2, 1)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    doorstep, data = sys.argv[1], sys.argv[2]
    model = sys.argv[3:4]
    manifest = json.load(open(os.path.join(data, "manifest.json")))
    samples = [
        s for s in manifest["samples"]
        if s["split"] == "test" and 20 <= s["height_m"] <= 30 and s.get("image_full")
    ]
    if not samples:
        sys.exit("no test samples from 20-30 m with full renders: run `doorstep dataset aerial` again")
    conf = np.zeros((CLASSES, CLASSES), np.int64)
    n = dict(interior=0, interior_hit=0, boundary=0, boundary_hit=0,
             fp_beside=0, fp_apart=0, blobs_apart=0, missed_whole=0, fn_outline=0)
    bushes = []  # (pixels, recall) per connected bush of the truth
    # Per class: [intersection, union] of truth with truth one pixel fatter,
    # and with truth one pixel thinner.
    one_px = np.zeros((CLASSES, 2, 2), np.int64)
    with tempfile.TemporaryDirectory() as tmp:
        for i, s in enumerate(samples):
            out = os.path.join(tmp, str(i))
            # No --height: the frame is segmented at its own scale, as by eval.
            cmd = [doorstep, "segment", "--image", os.path.join(data, s["image_full"]),
                   "--out", out]
            if model:
                cmd += ["--model", model[0]]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            truth = np.array(Image.open(os.path.join(data, s["label"])))
            pred = np.array(Image.open(os.path.join(out, "labels.png")))
            # `segment` writes labels at the photo's size (2x the labels').
            step = pred.shape[0] // truth.shape[0]
            pred = pred[::step, ::step]
            conf += np.bincount(truth.ravel().astype(np.int64) * CLASSES + pred.ravel(),
                                minlength=CLASSES * CLASSES).reshape(CLASSES, CLASSES)
            for c in range(CLASSES):
                t = truth == c
                for j, moved in enumerate((
                        ndimage.binary_dilation(t, structure=FOUR),
                        ndimage.binary_erosion(t, structure=FOUR, border_value=1))):
                    one_px[c, j] += ((t & moved).sum(), (t | moved).sum())
            tv, pv = truth == VEG, pred == VEG
            interior = ndimage.binary_erosion(tv, structure=FOUR, border_value=1)
            boundary = tv & ~interior
            n["interior"] += interior.sum()
            n["interior_hit"] += (interior & pv).sum()
            n["boundary"] += boundary.sum()
            n["boundary_hit"] += (boundary & pv).sum()
            beside = ndimage.binary_dilation(tv, structure=FOUR)
            fp = pv & ~tv
            n["fp_beside"] += (fp & beside).sum()
            n["fp_apart"] += (fp & ~beside).sum()
            blobs, count = ndimage.label(pv)
            n["blobs_apart"] += sum(1 for k in range(1, count + 1) if not tv[blobs == k].any())
            parts, count = ndimage.label(tv)
            for k in range(1, count + 1):
                part = parts == k
                hit = (part & pv).sum()
                bushes.append((part.sum(), hit / part.sum()))
                if hit == 0:
                    n["missed_whole"] += part.sum()
                else:
                    n["fn_outline"] += (part & boundary & ~pv).sum()
    inter = np.diag(conf)
    iou = inter / (conf.sum(0) + conf.sum(1) - inter)
    print(f"{len(samples)} test images from 20-30 m")
    print("IoU:", " ".join(f"{v:.3f}" for v in iou))
    with np.errstate(invalid="ignore", divide="ignore"):
        fat, thin = (one_px[:, j, 0] / one_px[:, j, 1] for j in (0, 1))
    print("IoU of the truth one pixel fatter:", " ".join(f"{v:.3f}" for v in fat))
    print("IoU of the truth one pixel thinner:", " ".join(f"{v:.3f}" for v in thin))
    print(f"vegetation recall: interior {n['interior_hit'] / n['interior']:.3f} "
          f"({n['interior']} px), boundary {n['boundary_hit'] / n['boundary']:.3f} ({n['boundary']} px)")
    fp = n["fp_beside"] + n["fp_apart"]
    print(f"false vegetation: {fp} px, {n['fp_beside']} beside a bush, {n['fp_apart']} apart "
          f"({n['blobs_apart']} predicted blobs touching no bush)")
    print("truth vegetation read as:", conf[VEG].tolist())
    print("predicted vegetation was:", conf[:, VEG].tolist())
    # The errors split in two: recognition (bushes missed whole, bushes drawn
    # where there is none: false pixels not touching a bush) and outline (a
    # found bush's boundary pixels missed, false pixels beside a bush); the
    # rest are interior pixels of found bushes. The IoU if either kind were
    # all put right and the other kept says which one the bar waits on.
    tp = conf[VEG, VEG]
    fn = conf[VEG].sum() - tp
    fp = conf[:, VEG].sum() - tp
    def veg_iou(tp, fp, fn):
        return tp / (tp + fp + fn)
    outline_fixed = veg_iou(tp + n["fn_outline"], fp - n["fp_beside"], fn - n["fn_outline"])
    recognition_fixed = veg_iou(tp + n["missed_whole"], fp - n["fp_apart"], fn - n["missed_whole"])
    print(f"vegetation errors: recognition {n['missed_whole']} px of bushes missed whole + "
          f"{n['fp_apart']} px drawn apart; outline {n['fn_outline']} px of found bushes' "
          f"boundaries missed + {n['fp_beside']} px beside; {fn - n['missed_whole'] - n['fn_outline']} "
          f"interior px of found bushes missed")
    print(f"vegetation IoU {veg_iou(tp, fp, fn):.3f}; with every outline error put right "
          f"{outline_fixed:.3f}; with every recognition error put right {recognition_fixed:.3f}")
    bushes = np.array(bushes)
    for lo, hi in [(1, 10), (10, 30), (30, 100), (100, 10**6)]:
        sel = (bushes[:, 0] >= lo) & (bushes[:, 0] < hi)
        if sel.any():
            print(f"bushes of {lo}-{hi} px: {sel.sum()}, {int(bushes[sel, 0].sum())} px, "
                  f"mean recall {bushes[sel, 1].mean():.2f}, missed whole {(bushes[sel, 1] == 0).sum()}")


if __name__ == "__main__":
    main()
