"""doorstep's SGM against OpenCV's StereoSGBM on the same pairs, one thread each.

Scores both with Middlebury's measures over every pixel that has a true
disparity (a missing disparity counts as bad, as in Middlebury's "all"):
bad-1.0, bad-2.0, the density, and the mean absolute error and bad-2.0 over
the pixels each method estimated. Times are the median of --repeat runs on
one thread (cv2.setNumThreads(1); doorstep's matcher is single-threaded),
wall clock for both, and the thread's CPU time beside it (OpenCV's by
time.thread_time(), doorstep's from its report). On the Middlebury pair the methods take turns for
--rounds rounds (doorstep, then OpenCV's two modes, then again), so that a
change in the machine's load hits all of them alike; the table gives the
median over the rounds and each round's ratio of OpenCV's time to
doorstep's.

Pairs: the vendored Middlebury "Motorcycle" pair, and held-out simulator
pairs rendered by `doorstep stereo --sim-seed N` (seeds no suite uses).

Run it through run.sh, which builds doorstep and sets up the pinned OpenCV.
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
MIDDLEBURY = ROOT / "crates/perception/tests/fixtures/middlebury-motorcycle"

# The brief's OpenCV parameters: 64 disparities, 5x5 blocks, P1/P2 as the
# OpenCV docs recommend for 3 channels, uniqueness 10 %, speckles 100/2.
BLOCK = 5
CHANNELS = 3


def read_pfm(path):
    with open(path, "rb") as f:
        magic = f.readline().strip()
        if magic != b"Pf":
            raise ValueError(f"{path}: not a grey PFM file")
        w, h = (int(v) for v in f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(4 * w * h), dtype="<f4" if scale < 0 else ">f4")
    img = data.reshape(h, w)[::-1].astype(np.float32)
    img[~np.isfinite(img)] = np.nan
    return img


def score(est, truth):
    has_truth = np.isfinite(truth)
    n = int(has_truth.sum())
    got = has_truth & np.isfinite(est)
    err = np.abs(est[got] - truth[got])
    estimated = int(got.sum())
    missing = n - estimated
    return {
        "truth_pixels": n,
        "estimated_pixels": estimated,
        "density": estimated / n,
        "bad1_all": (int((err > 1.0).sum()) + missing) / n,
        "bad2_all": (int((err > 2.0).sum()) + missing) / n,
        "bad2_estimated": float((err > 2.0).mean()) if estimated else 0.0,
        "mae_px": float(err.mean()) if estimated else 0.0,
    }


def opencv_sgbm(left, right, num_disp, mode, repeat):
    sgbm = cv2.StereoSGBM_create(
        minDisparity=0,
        numDisparities=num_disp,
        blockSize=BLOCK,
        P1=8 * CHANNELS * BLOCK * BLOCK,
        P2=32 * CHANNELS * BLOCK * BLOCK,
        uniquenessRatio=10,
        speckleWindowSize=100,
        speckleRange=2,
        mode=mode,
    )
    times = []
    raw = None
    c0 = time.thread_time()
    for _ in range(repeat):
        t0 = time.perf_counter()
        raw = sgbm.compute(left, right)
        times.append(1e3 * (time.perf_counter() - t0))
    cpu_ms = 1e3 * (time.thread_time() - c0) / repeat
    disp = raw.astype(np.float32) / 16.0
    disp[raw < 0] = np.nan  # OpenCV marks invalid pixels with (minDisparity - 1) * 16
    return disp, float(np.median(times)), cpu_ms


def doorstep(doorstep_bin, args, repeat):
    cmd = [str(doorstep_bin), "stereo", *args, "--json", "--repeat", str(repeat)]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


MODES = [("OpenCV SGBM (5 paths)", cv2.STEREO_SGBM_MODE_SGBM),
         ("OpenCV SGBM HH (8 paths)", cv2.STEREO_SGBM_MODE_HH)]


def compare(name, left_path, right_path, truth, num_disp, run_ours, repeat, rounds=1):
    """Runs doorstep (run_ours(), its JSON report) and OpenCV's modes in turn,
    rounds times; scores the last run of each."""
    left = cv2.imread(str(left_path), cv2.IMREAD_COLOR)
    right = cv2.imread(str(right_path), cv2.IMREAD_COLOR)
    ours_ms, cv_ms = [], {label: [] for label, _ in MODES}
    ours_cpu, cv_cpu = [], {label: [] for label, _ in MODES}
    disps = {}
    for _ in range(rounds):
        ours = run_ours()
        ours_ms.append(ours["match_ms"])
        ours_cpu.append(ours.get("match_cpu_ms") or float("nan"))
        for label, mode in MODES:
            disps[label], ms, cpu = opencv_sgbm(left, right, num_disp, mode, repeat)
            cv_ms[label].append(ms)
            cv_cpu[label].append(cpu)
    rows = []
    for label, _ in MODES:
        rows.append({"method": label, "ms": float(np.median(cv_ms[label])),
                     "ms_rounds": cv_ms[label],
                     "ratio_to_doorstep_rounds": [c / o for c, o in zip(cv_ms[label], ours_ms)],
                     "cpu_ms": float(np.median(cv_cpu[label])), "cpu_ms_rounds": cv_cpu[label],
                     "cpu_ratio_to_doorstep_rounds": [c / o for c, o in zip(cv_cpu[label], ours_cpu)],
                     **score(disps[label], truth)})
    rows.append({"method": "doorstep SGM (8 paths)", "ms": float(np.median(ours_ms)),
                 "ms_rounds": ours_ms, "cpu_ms": float(np.median(ours_cpu)), "cpu_ms_rounds": ours_cpu,
                 **ours["score"]})
    return {"pair": name, "size": f"{left.shape[1]}x{left.shape[0]}", "num_disparities": num_disp,
            "rounds": rounds, "rows": rows}


def print_table(result):
    print(f"\n{result['pair']} ({result['size']}, {result['num_disparities']} disparities, one thread)")
    print(f"{'method':28} {'bad-1.0':>8} {'bad-2.0':>8} {'density':>8} {'MAE px':>7} "
          f"{'bad-2 est':>9} {'ms':>8}")
    for r in result["rows"]:
        print(f"{r['method']:28} {100 * r['bad1_all']:7.2f}% {100 * r['bad2_all']:7.2f}% "
              f"{r['density']:8.3f} {r['mae_px']:7.3f} {100 * r['bad2_estimated']:8.2f}% "
              f"{r['ms']:8.1f}")
    if result["rounds"] > 1:
        for kind, key, ratio in [("wall-clock", "ms_rounds", "ratio_to_doorstep_rounds"),
                                 ("thread CPU", "cpu_ms_rounds", "cpu_ratio_to_doorstep_rounds")]:
            print(f"{result['rounds']} rounds, {kind} ms each (OpenCV / doorstep time in brackets):")
            ours = result["rows"][-1][key]
            print(f"  {'doorstep':26} " + " ".join(f"{v:7.1f}" for v in ours))
            for r in result["rows"][:-1]:
                print(f"  {r['method']:26} " + " ".join(
                    f"{v:7.1f} ({q:.2f}x)" for v, q in zip(r[key], r[ratio])))
        print("median thread CPU ms: " + ", ".join(f"{r['method']} {r['cpu_ms']:.1f}" for r in result["rows"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--doorstep", required=True, help="the doorstep binary")
    ap.add_argument("--out", default=str(ROOT / "out/bench-stereo"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=5,
                    help="turns each method takes on the Middlebury pair")
    ap.add_argument("--sim-seeds", default="5001-5010",
                    help="held-out simulator seeds, FIRST-LAST (empty for none)")
    ap.add_argument("--sim-max-disp", type=int, default=32)
    a = ap.parse_args()
    cv2.setNumThreads(1)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results = []

    truth = read_pfm(MIDDLEBURY / "disp0.pfm")
    run_ours = lambda: doorstep(a.doorstep, ["--left", str(MIDDLEBURY / "left.png"),  # noqa: E731
                                             "--right", str(MIDDLEBURY / "right.png"),
                                             "--truth", str(MIDDLEBURY / "disp0.pfm"),
                                             "--max-disp", "64", "--out",
                                             str(out / "middlebury")], a.repeat)
    results.append(compare("Middlebury Motorcycle (quarter size)", MIDDLEBURY / "left.png",
                           MIDDLEBURY / "right.png", truth, 64, run_ours, a.repeat, a.rounds))
    print_table(results[-1])

    if a.sim_seeds:
        first, last = (int(v) for v in a.sim_seeds.split("-"))
        sims = []
        for seed in range(first, last + 1):
            d = out / f"sim-{seed}"
            ours = doorstep(a.doorstep, ["--sim-seed", str(seed), "--max-disp",
                                         str(a.sim_max_disp), "--out", str(d)], a.repeat)
            r = compare(f"simulator house {seed}", d / "left.png", d / "right.png",
                        read_pfm(d / "truth.pfm"), a.sim_max_disp, lambda: ours, a.repeat)
            sims.append(r)
        results.extend(sims)
        print(f"\nheld-out simulator pairs {a.sim_seeds} (320x240, {a.sim_max_disp} disparities): "
              "bad-2.0 (all) per seed")
        methods = [r["method"] for r in sims[0]["rows"]]
        print(f"{'seed':>6} " + " ".join(f"{m:>26}" for m in methods))
        for r in sims:
            print(f"{r['pair'].split()[-1]:>6} " +
                  " ".join(f"{100 * x['bad2_all']:25.2f}%" for x in r["rows"]))
        for i, m in enumerate(methods):
            b2 = np.mean([r["rows"][i]["bad2_all"] for r in sims])
            dens = np.mean([r["rows"][i]["density"] for r in sims])
            b2e = np.mean([r["rows"][i]["bad2_estimated"] for r in sims])
            ms = np.median([r["rows"][i]["ms"] for r in sims])
            print(f"mean {m:26}: bad-2.0 (all) {100 * b2:.2f} %, density {dens:.3f}, "
                  f"bad-2.0 (estimated) {100 * b2e:.2f} %, median {ms:.1f} ms")

    (out / "results.json").write_text(json.dumps(
        {"opencv": cv2.__version__, "numpy": np.__version__, "results": results}, indent=1))
    print(f"\nOpenCV {cv2.__version__}; wrote {out / 'results.json'}")


if __name__ == "__main__":
    sys.exit(main())
