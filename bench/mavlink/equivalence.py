"""Flies the same deliveries in process and over MAVLink, and compares them.

For each house (a paper-20 seed) and target: `doorstep deliver --json` in
process (`--vehicle sim`), optionally the same with a baseline binary (to
show `--vehicle sim` unchanged, bit for bit), and `doorstep sim-vehicle` +
`doorstep deliver --vehicle mavlink:udp:127.0.0.1:PORT` in lockstep. Prints
a Markdown table and writes every result as JSON lines to --out.

usage: python3 bench/mavlink/equivalence.py --doorstep target/release/doorstep \
         --seeds 1,2,3 --targets back-yard,front-yard,front-paved \
         [--baseline /path/to/other/doorstep] --out out/mavlink-equivalence.jsonl
"""
import argparse
import json
import math
import socket
import subprocess
import sys
import time


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def deliver(binary, seed, target, extra=()):
    t0 = time.time()
    out = subprocess.run(
        [binary, "deliver", "--seed", str(seed), "--target", target, "--json", "--no-pictures",
         *extra],
        capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return None, out.stderr.strip(), time.time() - t0
    return out.stdout.strip(), "", time.time() - t0


def over_mavlink(binary, seed, target):
    port = free_port()
    server = subprocess.Popen(
        [binary, "sim-vehicle", "--listen", f"udp:127.0.0.1:{port}", "--seed", str(seed)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        line, err, wall = deliver(binary, seed, target,
                                  ("--vehicle", f"mavlink:udp:127.0.0.1:{port}"))
    finally:
        server.terminate()
        server.wait()
    return line, err, wall


def summary(r):
    if r is None:
        return "error"
    p = r.get("release_point")
    where = f"{r.get('region')}" if p else "held"
    return f"{'delivered' if r['success'] else 'failed'} ({where}) {r['time_s']:.2f} s"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--doorstep", required=True)
    ap.add_argument("--baseline")
    ap.add_argument("--seeds", required=True)
    ap.add_argument("--targets", default="back-yard,front-yard,front-paved")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rows = []
    with open(a.out, "a") as log:
        for seed in [int(s) for s in a.seeds.split(",")]:
            for target in a.targets.split(","):
                local, err_l, wall_l = deliver(a.doorstep, seed, target)
                base = None
                if a.baseline:
                    base, _, _ = deliver(a.baseline, seed, target)
                remote, err_r, wall_r = over_mavlink(a.doorstep, seed, target)
                lr = json.loads(local) if local else None
                rr = json.loads(remote) if remote else None
                same_bits = None if base is None else (base == local)
                dist = None
                if lr and rr and lr.get("release_point") and rr.get("release_point"):
                    p, q = lr["release_point"], rr["release_point"]
                    dist = math.dist((p["x"], p["y"]), (q["x"], q["y"]))
                same = bool(lr and rr and lr["success"] == rr["success"]
                            and lr.get("region") == rr.get("region")
                            and lr.get("lot") == rr.get("lot"))
                row = dict(seed=seed, target=target, in_process=summary(lr),
                           mavlink=summary(rr), same_outcome=same,
                           dt_s=(rr["time_s"] - lr["time_s"]) if lr and rr else None,
                           release_apart_m=dist, sim_bit_identical_to_baseline=same_bits,
                           wall_in_process_s=round(wall_l, 1), wall_mavlink_s=round(wall_r, 1),
                           errors=[e for e in (err_l, err_r) if e])
                log.write(json.dumps(dict(row, local=lr, remote=rr)) + "\n")
                log.flush()
                rows.append(row)
                print(json.dumps(row), file=sys.stderr, flush=True)
    print("| house | target | in process | over MAVLink (lockstep) | same outcome | "
          "time difference | release points apart | `--vehicle sim` = baseline, bit for bit |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        apart = "-" if r["release_apart_m"] is None else f"{r['release_apart_m']:.3f} m"
        dt = "-" if r["dt_s"] is None else f"{r['dt_s']:+.2f} s"
        bits = {None: "-", True: "yes", False: "NO"}[r["sim_bit_identical_to_baseline"]]
        print(f"| {r['seed']} | {r['target']} | {r['in_process']} | {r['mavlink']} | "
              f"{'yes' if r['same_outcome'] else 'NO'} | {dt} | {apart} | {bits} |")


if __name__ == "__main__":
    main()
