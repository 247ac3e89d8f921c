#!/usr/bin/env python3
"""Rows of the Table 2 tables of docs/sleeping.md from corner-dam-break results.

usage: table.py SLEEPY_SPH_BINARY DIR SIZE [RUN ...]

DIR holds, for each run NAME, NAME.json (written by `sleepy-sph bench --scene corner-dam-break
--out` or by the `corner_thresholds` example) and NAME.time ("user sys wall" seconds, from
`/usr/bin/time -f "%U %S %e"`). The runs named off_SIZE and off_jitter_SIZE are the reference
and the chaos floor; RUN defaults to every other NAME ending in _SIZE. Speed-ups are CPU-time
ratios (user + sys) against off_SIZE.
"""
import json, os, subprocess, sys

def load(d, name):
    r = json.load(open(os.path.join(d, name + ".json")))
    t = os.path.join(d, name + ".time")
    r["cpu_s"] = sum(map(float, open(t).read().split()[:2])) if os.path.exists(t) else None
    return r

def rms(binary, d, a, b):
    out = subprocess.run([binary, "compare", "--threads", "1", os.path.join(d, a + ".json"),
                          os.path.join(d, b + ".json")], check=True, capture_output=True, text=True)
    return [x["height_rms_spacings"] for x in json.loads(out.stdout)["rms"]]

def awake_at(r, ts):
    out = []
    for t in ts:
        row = min(r["awake_fraction"], key=lambda x: abs(x[0] - t))
        out.append("%.0f (%.0f)" % (100 * row[1], 100 * row[2]))
    return " / ".join(out)

def main():
    binary, d, size = sys.argv[1], sys.argv[2], sys.argv[3]
    runs = sys.argv[4:] or sorted(f[:-5] for f in os.listdir(d) if f.endswith("_%s.json" % size)
                                  and f[:-5] not in ("off_" + size, "off_jitter_" + size)
                                  or (f.endswith(".json") and ("_%s_" % size) in f))
    off = load(d, "off_" + size)
    floor = rms(binary, d, "off_" + size, "off_jitter_" + size) \
        if os.path.exists(os.path.join(d, "off_jitter_%s.json" % size)) else None
    bound = [max(1.0, 2 * f) for f in floor] if floor else [1.0] * 4
    print("particles %d, spacing %.2f mm, steps (off) %d" % (off["particles"], 1e3 * off["spacing"], off["steps"]))
    if floor:
        print("chaos floor at 1/2/4/6 s: " + " / ".join("%.2f" % f for f in floor)
              + "; bound " + " / ".join("%.2f" % b for b in bound))
    print("| run | wall s | CPU s | speed-up (CPU) | awake (active) % at 1 / 2 / 3 / 4 / 5 / 6 s | mean active | density error mean / max | height RMS vs off at 1 / 2 / 4 / 6 s | bound met? |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    def row(name, r, e):
        act = sum(x[2] for x in r["awake_fraction"]) / len(r["awake_fraction"])
        sp = "%.2f" % (off["cpu_s"] / r["cpu_s"]) if r["cpu_s"] and off["cpu_s"] else "-"
        cpu = "%.0f" % r["cpu_s"] if r["cpu_s"] else "-"
        if e is None:
            es, met = "-", "-"
        else:
            es = " / ".join("%.2f" % x for x in e)
            miss = [t for t, x, b in zip((1, 2, 4, 6), e, bound) if x > b]
            met = "yes" if not miss else "no: " + ", ".join("%d s" % t for t in miss)
        print("| %s | %.0f | %s | %s | %s | %.0f %% | %.2f / %.1f %% | %s | %s |" % (
            name, r["wall_s"], cpu, sp, awake_at(r, (1, 2, 3, 4, 5, 6)), 100 * act,
            100 * r["density_error_mean"], 100 * r["density_error_max"], es, met))
    row("off_" + size, off, None)
    if floor:
        row("off_jitter_" + size, load(d, "off_jitter_" + size), floor)
    for name in runs:
        row(name, load(d, name), rms(binary, d, "off_" + size, name))

main()
