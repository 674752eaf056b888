"""Where the door prior lands: each aerial view's door prior put on the ground
and measured against the scene's true front door (docs/mission.md, "Where the
door prior lands").

For each episode, fly it with `doorstep deliver ... --out TRACES/NAME` (the
`rerun:` lines of a `bench --targets front-door` run; the views all come
before the end of the descent, so a run may be stopped there), and write the
suite's scenes with `doorstep scene --seeds A..B --out SCENES`. Then:

usage: python3 bench/door_prior/where_the_prior_lands.py --traces TRACES --scenes SCENES

TRACES/NAME must start `seed-N-` (N the generator seed), as `seed-8016-46`.
Prints, per door placement, how often the prior the door stage takes (the
median of the strongest rule's points over every view) and the latest view's
prior lie within 2, 3 and 5 m of the true door, and how often the stage's
prior lies within 3 m of the garage door instead.

Each prior is back-projected as the down camera sees the ground at the
view's height (0.0823 m a pixel at 21.128 m on the 512 px image) from the
trajectory's estimated pose nearest the view's time; the script prints the
largest disagreement with the views' own safe-spot back-projection as a check.
"""
import argparse
import glob
import json
import math
import os

RANK = {"front-walkway": 0, "walkway-end": 1, "side-strip": 2}


def world_priors(trace):
    traj = trace["trajectory"]
    out, errs = [], []
    for e in trace["events"]:
        if e["event"] != "perceived":
            continue
        s = min(traj, key=lambda t: abs(t["time_s"] - e["time_s"]))
        p, h, yaw = s["p_est"], e["height_m"], s["yaw"]
        scale = 0.0823 * h / 21.128
        a = yaw - math.pi / 2

        def ground(u, v):
            cx, cy = (u - 256) * scale, -(v - 256) * scale
            return (p[0] + cx * math.cos(a) - cy * math.sin(a),
                    p[1] + cx * math.sin(a) + cy * math.cos(a))

        spot = e["plan"].get("safe_spot")
        if spot:
            g = spot["ground_world_est"]
            errs.append(math.dist(g[:2], ground(spot["pixel"]["u"], spot["pixel"]["v"])))
        prior = e["plan"].get("door_prior")
        if prior:
            out.append((prior["rule"], ground(*prior["contact_px"])))
    return out, errs


def median(points):
    xs = sorted(p[0] for p in points)
    ys = sorted(p[1] for p in points)
    n = len(points)
    return ((xs[(n - 1) // 2] + xs[n // 2]) / 2, (ys[(n - 1) // 2] + ys[n // 2]) / 2)


def stage_prior(priors):
    if not priors:
        return None
    best = min(RANK[r] for r, _ in priors)
    return median([p for r, p in priors if RANK[r] == best])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--traces", required=True)
    ap.add_argument("--scenes", required=True)
    a = ap.parse_args()
    rows, worst = [], 0.0
    for f in sorted(glob.glob(os.path.join(a.traces, "seed-*", "trace.json"))):
        seed = int(os.path.basename(os.path.dirname(f)).split("-")[1])
        scene = json.load(open(os.path.join(a.scenes, f"seed-{seed}", "scene.json")))
        house = scene["lots"][scene["recipient"]]["house"]
        front = [d for d in house["doors"] if d["kind"] == "front"][0]
        garage = [d["position"] for d in house["doors"] if d["kind"] == "garage"]
        priors, errs = world_priors(json.load(open(f)))
        worst = max([worst] + errs)
        stage = stage_prior(priors)
        last = priors[-1][1] if priors else None
        rows.append({
            "placement": front["placement"],
            "stage": None if stage is None else math.dist(stage, front["position"]),
            "last": None if last is None else math.dist(last, front["position"]),
            "at_garage": bool(stage and garage and math.dist(stage, garage[0]) <= 3.0
                              and math.dist(stage, front["position"]) > 3.0),
        })
    print(f"{len(rows)} episodes; largest back-projection disagreement {worst:.2f} m")
    for placement in sorted({r["placement"] for r in rows}) + [None]:
        sel = [r for r in rows if placement is None or r["placement"] == placement]
        for key in ("stage", "last"):
            d = [r[key] for r in sel if r[key] is not None]
            within = " ".join(f"<={m} m {sum(x <= m for x in d)}" for m in (2, 3, 5))
            print(f"{placement or 'all':12s} {key:5s} n={len(sel)} {within} none {len(sel) - len(d)}")
        print(f"{placement or 'all':12s} stage prior at the garage door: {sum(r['at_garage'] for r in sel)}")


if __name__ == "__main__":
    main()
