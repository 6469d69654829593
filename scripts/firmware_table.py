"""Prints the Cortex-M4F table from the files scripts/firmware-report wrote,
and checks the budgets: exits with status 1 when a figure exceeds its limit.

Each budget has the target set for it and the limit enforced: the target
where it is met; where it is not, the measured level with a small margin,
so that the cost cannot grow unnoticed while the target stands."""

import re
import sys
import tomllib
from pathlib import Path

BLOCKS = [
    ("step_torque", "whole step (trajectory + estimator + compensator), torque out"),
    ("step", "whole step, every output kept (logging)"),
    ("trajectory", "trajectory: task reference"),
    ("accelerometers", "accelerometer pair decoding + estimator input"),
    ("estimator", "load estimator (Kalman filter)"),
    ("compensator", "compensator step (F1, observer, Cfb, (28)-(29), supervisor)"),
    ("reference", "  F1 (10) + F2 (9)"),
    ("observer", "  FF-A observer (27)"),
    ("controller", "  Cfb (11)"),
    ("load_compensation", "  load-side compensation (28)-(29)"),
    ("supervisor", "  supervisor accumulation (30)"),
    ("static_map", "baseline FF-S: static map (31), Fhat"),
    ("dob", "baseline DOB: disturbance observer, Fhat"),
]


def sections(path: Path) -> dict[str, int]:
    out = {}
    for line in path.read_text().splitlines():
        f = line.split()
        if len(f) >= 2 and f[0].startswith(".") and f[1].isdigit():
            out[f[0]] = int(f[1])
    return out


def symbols(path: Path) -> dict[str, int]:
    """Code and data symbols (`llvm-nm --print-size`): name without its
    hash -> bytes."""
    out: dict[str, int] = {}
    for line in path.read_text().splitlines():
        f = line.split(maxsplit=3)
        if len(f) == 4 and f[2].lower() in ("t", "r", "d"):
            name = re.sub(r"::h[0-9a-f]{16}$", "", f[3])
            name = name.replace("$LT$", "<").replace("$GT$", ">")
            out[name] = out.get(name, 0) + int(f[1], 16)
    return out


# (figure, target, enforced limit), from the file beside the firmware's
# memory.x, which gives the reasons; the figures are computed in main(), in
# the file's order.
BUDGETS_FILE = Path(__file__).resolve().parents[1] / "crates" / "hafc-firmware" / "budgets.toml"
BUDGETS = [(b["name"], b["target"], b["limit"])
           for b in tomllib.loads(BUDGETS_FILE.read_text())["budget"]]


def budgets(measured: dict[str, float]) -> bool:
    """Prints the budget table; `False` if a figure exceeds its limit."""
    print()
    print("| budget | target | limit enforced | measured | |")
    print("|---|---:|---:|---:|---|")
    ok = True
    for name, target, limit in BUDGETS:
        m = measured[name]
        if m <= target:
            verdict = "met"
        elif m <= limit:
            verdict = "missed; within the regression limit"
        else:
            verdict = "**over the limit**"
            ok = False
        print(f"| {name} | {target} | {limit} | {m:.0f} | {verdict} |")
    return ok


def table(runs: list[str], rows: list[tuple[str, str]], cell) -> None:
    """One markdown table: a row per block, a column per run; `cell(run, key)`
    gives the text."""
    print("| block | " + " | ".join(runs) + " |")
    print("|---|" + "---:|" * len(runs))
    for key, label in rows:
        print(f"| {label} | " + " | ".join(cell(r, key) for r in runs) + " |")


def main(out: Path) -> None:
    log = out / "target.log"
    lines = [l.split() for l in log.read_text().splitlines()]
    if ["end"] not in lines:
        sys.exit(f"{log}: the firmware did not finish")
    insns, ticks = next((int(l[1]), int(l[2])) for l in lines if l[0] == "calibration")
    per_tick = insns / ticks
    probe = next(int(l[1]) / int(l[2]) for l in lines if l[0] == "probe")
    blocks: dict[tuple[str, str], float] = {}
    worst: dict[tuple[str, str], tuple[float, int]] = {}
    overhead = 0.0  # of the worst-case runs' bookkeeping, on the means
    for l in lines:
        if l[0] == "block":
            run, name, calls, t = l[1], l[2], int(l[3]), int(l[4])
            blocks[(run, name)] = (t / calls - probe) * per_tick
    for l in lines:
        if l[0] == "worst":
            run, name, calls, t = l[1], l[2], int(l[3]), int(l[4])
            worst[(run, name)] = ((int(l[5]) - probe) * per_tick, int(l[6]))
            if (run, name) in blocks and name != "loop":
                overhead = max(overhead, (t / calls - probe) * per_tick - blocks[(run, name)])
    samples = next(int(l[1]) for l in lines if l[0] == "samples")
    size = {l[1]: int(l[2]) for l in lines if l[0] == "bytes"}
    stack_replay = next(int(l[1]) for l in lines if l[0] == "stack")

    fp, base = sections(out / "footprint.size"), sections(out / "baseline.size")
    loaded = sections(out / "loaded.size")
    flash = lambda s: s.get(".text", 0) + s.get(".rodata", 0) + s.get(".data", 0)
    stack = {
        b: int((out / f"{b}.log").read_text().split()[1]) for b in ("footprint", "baseline")
    }

    runs = ["full-q0", "full-q1", "steady-q0", "steady-q1"]
    print()
    print(f"Cortex-M4F (QEMU mps2-an386, -icount shift=0): {per_tick:.1f} instructions per "
          f"SysTick tick, {samples} recorded samples per run, averages per call")
    print()
    mean = lambda r, k: "-" if (r, k) not in blocks else f"{blocks[(r, k)]:.0f}"  # noqa: E731
    table(runs, BLOCKS, mean)
    print()
    print("runs: estimator gain `full` (covariance propagated) or `steady` (precomputed gains);")
    print("supervisor held in q0 (FF-A adapting) or q1 (load-side compensation on); `faults`: the")
    print("same readings with a non-finite encoder reading every 50 samples (rejected) and a 1 rad")
    print("encoder jump 20 samples later (saturation), supervisor free")
    print()
    wruns = runs + ["full-faults", "steady-faults"]
    print(f"Worst case per call, instructions (to the {per_tick:.0f} of one SysTick tick), "
          "and the sample where it occurred; the bookkeeping of these runs adds up to "
          f"{overhead:.0f} instructions to a block's mean")
    print()
    table(wruns, BLOCKS, lambda r, k: "-" if (r, k) not in worst
          else f"{worst[(r, k)][0]:.0f} (#{worst[(r, k)][1]})")
    print()
    print("Averages with the faults forced")
    print()
    table(["full-faults", "steady-faults"], BLOCKS[:6], mean)
    print()
    print("| footprint | bytes |")
    print("|---|---:|")
    print(f"| flash: hafc (footprint image - baseline image, .text+.rodata+.data) | "
          f"{flash(fp) - flash(base)} |")
    print(f"| flash: hafc with the parameters loaded at run time (`loaded` image - baseline) | "
          f"{flash(loaded) - flash(base)} |")
    print(f"| RAM: axis state (`AxisState<f32>`) | {size['AxisState']} |")
    print(f"| RAM: axis parameters (`Axis<f32>`, built at start-up) | {size['Axis']} |")
    print(f"| stack: build + step (footprint - baseline) | "
          f"{stack['footprint'] - stack['baseline']} |")
    print(f"| stack: whole replay harness | {stack_replay} |")
    if "StreamState" in size:
        print(f"| RAM: setpoint stream (`StreamState<f32, 160>`, recommended depth) | "
              f"{size['StreamState']} |")
    streams = [l for l in lines if l[0] == "stream"]
    if streams:
        print()
        print("Streamed setpoints: the front end per sample (a push and the next motion), "
              "instructions, on top of the axis step")
        print()
        print("| setpoints carry | mean | worst |")
        print("|---|---:|---:|")
        for l in streams:
            sends, calls, t, mx = l[1], int(l[2]), int(l[3]), int(l[4])
            what = "position only (4 derivatives derived)" if sends == "position" else \
                "position and 4 derivatives"
            print(f"| {what} | {(t / calls - probe) * per_tick - overhead:.0f} | "
                  f"{(mx - probe) * per_tick:.0f} |")
    ext = [r for r in ("extended-q0", "extended-q1") if (r, "compensator") in blocks]
    if ext:
        print()
        print("With the extensions (`HybridExtended`: the load-torque term (7a), the payload "
              "estimate (9a) and its gravity torque (9b) on, as docs/changing-world.md configures them; steady-state estimator), "
              "instructions per call, the Hybrid-only build on the same readings in brackets")
        print()
        print("| run | compensator step | whole axis step (torque out) |")
        print("|---|---:|---:|")
        for r in ext:
            b = "steady-" + r.split("-")[1]
            print(f"| {r} | {blocks[(r, 'compensator')]:.0f} ({blocks[(b, 'compensator')]:.0f}) | "
                  f"{blocks[(r, 'step_torque')]:.0f} ({blocks[(b, 'step_torque')]:.0f}) |")
    ext_log = out / "extended_replay.log"
    if ext_log.exists():
        el = [l.split() for l in ext_log.read_text().splitlines()]
        if ["end"] not in el:
            sys.exit(f"{ext_log}: the firmware did not finish")
        ei, et = next((int(l[1]), int(l[2])) for l in el if l[0] == "calibration")
        ep = next(int(l[1]) / int(l[2]) for l in el if l[0] == "probe")
        ext = {(l[1], l[2]): (int(l[4]) / int(l[3]) - ep) * ei / et for l in el if l[0] == "block"}
        ext_fp = sections(out / "extended.size")
        ext_stack = int((out / "extended.log").read_text().split()[1])
        print()
        print("With the extensions (`HybridExtended`: the load-torque term (7a), the payload "
              "estimate (9a) and its gravity torque (9b) on, as docs/changing-world.md configures them; steady-state estimator; "
              "image `extended_replay`), instructions per call, the Hybrid-only build's on the "
              "same readings in brackets")
        print()
        print("| run | compensator step | whole axis step (torque out) |")
        print("|---|---:|---:|")
        for m in ("q0", "q1"):
            r, b = f"extended-{m}", f"steady-{m}"
            print(f"| {r} | {ext[(r, 'compensator')]:.0f} ({blocks[(b, 'compensator')]:.0f}) | "
                  f"{ext[(r, 'step_torque')]:.0f} ({blocks[(b, 'step_torque')]:.0f}) |")
        print()
        print(f"| flash: hafc with the extensions (`extended` image - baseline) | "
              f"{flash(ext_fp) - flash(base)} B (Hybrid-only {flash(fp) - flash(base)} B) |")
        print(f"| stack: build + step with the extensions (`extended` - baseline) | "
              f"{ext_stack - stack['baseline']} B |")
    bus = sections(out / "bus.size")
    bus_stack = int((out / "bus.log").read_text().split()[1])
    per_sync = {l[1]: ((int(l[3]) / int(l[2]) - probe) * per_tick, (int(l[4]) - probe) * per_tick)
                for l in lines if l[0] == "bus"}
    run = next(l for l in lines if l[0] == "busrun")
    if run[1] != "4":
        sys.exit(f"{log}: the drive on the bus did not reach Operation enabled (state {run[1]})")
    print()
    print("The drive on a bus (image `bus`: `footprint` as the STM32G474 example composes it, "
          "the CANopen node, the CiA 402 profile and the dictionary's values (`BusDrive`), the "
          "setpoint stream the bus fills, the learned-state record as a domain object, and the "
          "friction map and gains writable over the bus, which validates a configuration on "
          "the target; not in the Hybrid-only image above). Per cycle, instructions, on the "
          f"recorded readings ({samples} cycles in Operation enabled, cyclic synchronous "
          "position, the configuration's task streamed)")
    print()
    print("| what | mean | worst |")
    print("|---|---:|---:|")
    rows = [("frames", "per SYNC: RPDO1 (controlword, target position, torque offset), then the "
                       "SYNC with its TPDO1 (statusword, position, torque), through the node"),
            ("motion", "per sample: the SYNC's setpoint into the stream and the sample's motion "
                       "(`BusDrive::motion`, with the stream's front end)"),
            ("report", "per sample: the loop's values back to the profile (`BusDrive::report`)")]
    for key, label in rows:
        m, w = per_sync[key]
        print(f"| {label} | {m:.0f} | {w:.0f} |")
    print()
    print("| what | value |")
    print("|---|---:|")
    print(f"| flash: the drive on a bus (`bus` image - `footprint`) | {flash(bus) - flash(fp)} B |")
    print(f"| stack: the axis and the bus (`bus` - baseline) | {bus_stack - stack['baseline']} B |")
    if (out / "footprint.nm").exists():
        fs, bs = symbols(out / "footprint.nm"), symbols(out / "baseline.nm")
        extra = sorted(((n, v - bs.get(n, 0)) for n, v in fs.items() if v > bs.get(n, 0)),
                       key=lambda kv: -kv[1])
        total = sum(v for _, v in extra)
        print()
        print(f"What takes the flash: the footprint image's symbols beyond the baseline's "
              f"({total} B in {len(extra)} symbols; `llvm-nm --print-size`), the largest:")
        print()
        print("| symbol | bytes |")
        print("|---|---:|")
        for name, v in extra[:14]:
            print(f"| `{name}` | {v} |")
        rest = sum(v for _, v in extra[14:])
        print(f"| the other {len(extra) - 14} | {rest} |")
    steady = ["steady-q0", "steady-q1", "steady-faults"]
    within = budgets({
        BUDGETS[0][0]: max(blocks[(r, "compensator")] for r in runs),
        BUDGETS[1][0]: max(blocks[(r, "step_torque")] for r in steady),
        BUDGETS[2][0]: max(worst[(r, "step_torque")][0] for r in steady),
        BUDGETS[3][0]: max(blocks[(r, "step_torque")] for r in ["full-q0", "full-q1", "full-faults"]),
        BUDGETS[4][0]: flash(fp) - flash(base),
        BUDGETS[5][0]: per_sync["frames"][0] + per_sync["report"][0],
        BUDGETS[6][0]: flash(bus) - flash(fp),
    })
    print()
    dev = (out / "deviation.txt").read_text().split("\n")
    print("| f32 target vs f64 host | max abs(du) N m | rms du | ties | max abs(du) at ties |"
          " max abs(dthhat_l) rad | f32 host vs target, max abs(du) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for l in filter(None, dev):
        f = l.split()
        kv = dict(zip(f[2::2], f[3::2]))
        print(f"| {f[1]} | {kv['u']} | {kv['rms']} | {kv['boundary_ties']} | {kv['u_tie']} | "
              f"{kv['theta_l_hat']} | {kv['host_f32_u']} |")
    if not within:
        sys.exit("a firmware budget is exceeded (table above)")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
