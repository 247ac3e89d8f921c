#!/usr/bin/env python3
"""Table 2 at T_rest + 1 s from the JSON of `sleepy-sph bench --scene corner-dam-break`.

usage: rest_table.py STANDARD.json [--jitter J.json] MODE.json ...
T_rest is the standard run's `rest_time`; every figure is over 0..T_rest+1 s: CPU time from
each run's `cost` series (process user + system from /proc/self/stat, build excluded;
interpolated between 0.1-s entries), height-map RMS at T_rest+1 against the standard run's.
"""
import json, math, sys

def load(p):
    with open(p) as f:
        return json.load(f)

def at(series, t, col):
    prev = None
    for e in series:
        if abs(e[0] - t) < 1e-6:
            return e[col]
        if e[0] > t and prev is not None:
            w = (t - prev[0]) / (e[0] - prev[0])
            return prev[col] + w * (e[col] - prev[col])
        prev = e
    return float("nan")

def hmap(r, t):
    for tt, m in r["height_maps"]:
        if abs(tt - t) < 1e-6:
            return m
    return None

def rms(a, b):
    return math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)) / len(a))

args = sys.argv[1:]
std = load(args.pop(0))
jit = None
if args and args[0] == "--jitter":
    args.pop(0)
    jit = load(args.pop(0))
tr = std["rest_time"]
if tr is None:
    sys.exit("the standard run did not come to rest")
t1 = round(tr + 1.0, 6)
ref = hmap(std, t1)
cpu_std = at(std["cost"], t1, 2)
floor = rms(hmap(jit, t1), ref) if jit else float("nan")
bound = max(1.0, 2 * floor) if jit else 1.0
print(f"alpha {std['viscosity_alpha']}, particles {std['particles']}, T_rest {tr:.2f} s, T_rest+1 {t1:.2f} s")
print(f"standard CPU 0..T_rest+1: {cpu_std:.1f} s (wall {at(std['cost'], t1, 1):.0f} s); chaos floor {floor:.3f}; bound {bound:.2f}")
print("| run | CPU s to T_rest+1 | wall s to T_rest+1 | speed-up (CPU) | height RMS at T_rest+1 (spacings) | mean active % (awake %) to T_rest+1 | sleep energy removed J/s (run's span) | sleep momentum removed kg m/s² | floor met? |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
summary = []
for r in ([std] + ([jit] if jit else []) + [load(p) for p in args]):
    c = at(r["cost"], t1, 2)
    w = at(r["cost"], t1, 1)
    m = hmap(r, t1)
    e = rms(m, ref) if m else float("nan")
    af = [a for a in r["awake_fraction"] if a[0] <= t1 + 1e-6]
    act = 100 * sum(a[2] for a in af) / len(af)
    awk = 100 * sum(a[1] for a in af) / len(af)
    sp = cpu_std / c
    name = r["sleep"] + (f" jitter {r['jitter']}" if r["jitter"] else "")
    met = "-" if r["sleep"] == "off" else ("yes" if sp >= {46656: 1.41, 97336: 1.87}.get(r["particles"], 99) and e <= bound else "no")
    print(f"| {name} | {c:.1f} | {w:.0f} | {sp:.2f} | {e:.3f} | {act:.1f} ({awk:.1f}) | {r['sleep_energy_removed_per_s']:.3g} (0..{r['simulated_s']:.1f} s) | {r['sleep_momentum_removed_per_s']:.3g} | {met} |")
    if r["sleep"] != "off":
        fl = {46656: 1.41, 97336: 1.87}.get(r["particles"], float("nan"))
        summary.append(f"| {r['sleep']} | {sp:.2f} | {e:.2f} | {bound:.2f} | {'met' if sp >= fl else 'missed'} | {'within' if e <= bound else f'missed by {e - bound:.2f}'} | {met} |")
print()
print("\n".join(summary))
