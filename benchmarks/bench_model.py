"""Timings of ActionModelCQDC.calc / calcDiff as a node of the MPC sees them.

States are those of a real rotation: the plans (x, u of every node) that the
contact-implicit MPC makes during a closed-loop run (yaw rate 0.79 rad/s,
CQDC plant), so contacts make and break as in use. They are replayed plan
after plan through a ShootingProblem of the MPC's horizon (1 thread): node k
of the problem sees node k of plan after plan, as in the MPC (what a data
keeps from call to call is what a node keeps), and no state is evaluated
twice in a row. Each timing is one problem.calc (or calcDiff) in
C++ divided by the number of nodes (the terminal node's cost-only call is
included). The same model differentiated by crocoddyl.ActionModelNumDiff is
timed beside it (NumDiff also differentiates the cost Hessian numerically), and
the same states through the whole-hand model (the palm and every link
paired with the object too, `load_system(name, "whole_hand")`). The egg, a
convex mesh of 194 vertices free on the table (`scenes/egg.toml`), is a case
beside the spheres: ``mesh_to_sphere`` is its node's time over free_sphere's.

    python benchmarks/bench_model.py [--calls 2000] [--passes 3] [--out results/bench_model.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import crocoddyl
import numpy as np

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.systems.shapes import vertex_count


def make_model(system: cq.System) -> cq.ActionModelCQDC:
    costs = crocoddyl.CostModelSum(system.state, system.nu)
    residual = cq.ResidualModelConfiguration(system.state, system.q0, system.nu)
    costs.addCost("state", crocoddyl.CostModelResidual(system.state, residual), 1.0)
    costs.addCost("control", crocoddyl.CostModelResidual(system.state, crocoddyl.ResidualModelControl(system.state, system.nu)), 0.04)
    return cq.ActionModelCQDC(system, costs, h=0.1, kappa=100.0)


def plans(system: cq.System, calls: int) -> tuple[int, list, list]:
    """The horizon and the (xs, us) of every plan of a closed-loop MPC rotation
    (enough plans for `calls` node evaluations)."""
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79))
    xs: list[list[np.ndarray]] = []
    us: list[list[np.ndarray]] = []

    def record(_: int, result: cq.MPCResult) -> None:
        xs.append(list(result.xs))
        us.append(list(result.us))

    cq.run_closed_loop(mpc, cq.CQDCPlant(system), -(-calls // mpc.horizon), callback=record)
    return mpc.horizon, xs, us


def replay(model: cq.ActionModelCQDC, system: cq.System, horizon: int, xs: list, us: list,
           passes: int = 1) -> dict:
    """Per-node times of calc and calcDiff, plan after plan, and the Newton
    iterations of every node's calc; with ``passes`` > 1 the replay is run
    again and ``fastest`` holds each plan's fastest pass (on a shared or
    virtual machine the other work is then mostly left out)."""
    problem = crocoddyl.ShootingProblem(system.q0, [model] * horizon, model)
    problem.nthreads = 1
    times = np.empty((passes, len(xs), 2))
    iterations, active = [], []
    for p in range(passes):
        for k, (x, u) in enumerate(zip(xs, us)):
            start = time.perf_counter()
            problem.calc(x, u)
            middle = time.perf_counter()
            problem.calcDiff(x, u)
            times[p, k] = (middle - start, time.perf_counter() - middle)
            if p == 0:
                for data in problem.runningDatas:
                    iterations.append(data.iterations)
                    active.append(sum(c.active for c in data.contacts))
    times *= 1e6 / horizon
    fastest = times.min(axis=0)
    return {"calc": times[0, :, 0], "calcDiff": times[0, :, 1], "fastest_calc": fastest[:, 0],
            "fastest_calcDiff": fastest[:, 1], "iterations": np.array(iterations),
            "active": np.array(active)}


def time_calls(function, args: list, repeat: int = 1) -> np.ndarray:
    samples = np.empty(len(args))
    for i, a in enumerate(args):
        start = time.perf_counter()
        for _ in range(repeat):
            function(*a)
        samples[i] = (time.perf_counter() - start) / repeat * 1e6
    return samples


def summary(samples: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(samples)), "p95_us": float(np.percentile(samples, 95)), "calls": int(samples.size)}


def iteration_summary(iterations: np.ndarray) -> dict:
    return {"median": float(np.median(iterations)), "mean": float(np.mean(iterations)),
            "p95": float(np.percentile(iterations, 95)), "max": int(iterations.max())}


def bench_system(name: str, calls: int, passes: int) -> dict:
    system = cq.load_system(name)
    model = make_model(system)
    horizon, xs, us = plans(system, calls)
    default = replay(model, system, horizon, xs, us, passes)
    numdiff = crocoddyl.ActionModelNumDiff(model, True)
    numdiff_data = numdiff.createData()
    nodes = [(x[k], u[k]) for x, u in zip(xs, us) for k in range(horizon)]
    subset = nodes[:: max(1, len(nodes) // 100)]
    # NumDiff's perturbed states may have no derivatives (a mesh's barrier Hessian singular
    # near a change of feature): those are left out and counted.
    usable = []
    for x, u in subset:
        try:
            numdiff.calc(numdiff_data, x, u)
            numdiff.calcDiff(numdiff_data, x, u)
            usable.append((x, u))
        except ValueError:
            pass
    nd = time_calls(lambda x, u: (numdiff.calc(numdiff_data, x, u), numdiff.calcDiff(numdiff_data, x, u)), usable)
    whole_hand = None
    try:
        hand = cq.load_system(name, "whole_hand")
    except ValueError:  # the model pairs whole hands with sphere objects only
        hand = None
    if hand is not None:  # the same states through the model with every hand body
        timed = replay(make_model(hand), hand, horizon, xs, us, passes)
        node = float(np.median(timed["calc"]) + np.median(timed["calcDiff"]))
        fastest = float(np.median(timed["fastest_calc"]) + np.median(timed["fastest_calcDiff"]))
        whole_hand = {"pairs": len(hand.pair_names), "calc": summary(timed["calc"]),
                      "calcDiff": summary(timed["calcDiff"]), "calc_plus_calcDiff_median_us": node,
                      "fastest_calc_plus_calcDiff_median_us": fastest,
                      "ratio_to_fingertips": node / float(np.median(default["calc"])
                                                          + np.median(default["calcDiff"])),
                      "newton_iterations": iteration_summary(timed["iterations"]),
                      "active_pairs_mean": float(np.mean(timed["active"]))}
    collision = system.scene.collision_model
    shape = collision.geometryObjects[collision.getGeometryId(system.scene.object_geometry)]
    return {
        "system": name,
        "object_vertices": vertex_count(shape.geometry),
        "nq": system.nq,
        "nv": system.nv,
        "pairs": len(system.pair_names),
        "horizon": horizon,
        "calc": summary(default["calc"]),
        "calcDiff": summary(default["calcDiff"]),
        "calc_plus_calcDiff_median_us": float(np.median(default["calc"]) + np.median(default["calcDiff"])),
        "fastest_of_passes": {
            "passes": passes,
            "calc_median_us": float(np.median(default["fastest_calc"])),
            "calcDiff_median_us": float(np.median(default["fastest_calcDiff"])),
        },
        "newton_iterations": iteration_summary(default["iterations"]),
        "active_pairs_mean": float(np.mean(default["active"])),
        "numdiff_calc_plus_calcDiff": summary(nd),
        "numdiff_states_without_derivatives": len(subset) - len(usable),
        "whole_hand": whole_hand,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--systems", nargs="+", default=["rotz_sphere", "free_sphere", "egg"])
    parser.add_argument("--passes", type=int, default=3,
                        help="replays of the same plans; each plan's fastest is reported beside the first")
    parser.add_argument("--out", type=Path, default=Path("results/bench_model.json"))
    args = parser.parse_args()
    report = {
        "benchmark": "ActionModelCQDC calc/calcDiff",
        "machine": {"processor": platform.processor() or platform.machine(), "python": platform.python_version()},
        "results": [],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for name in args.systems:
        report["results"].append(bench_system(name, args.calls, args.passes))
        args.out.write_text(json.dumps(report, indent=2))  # written as it goes
        r = report["results"][-1]
        print(f"{name}: calc {r['calc']['median_us']:.1f} us (p95 {r['calc']['p95_us']:.1f}), "
              f"calcDiff {r['calcDiff']['median_us']:.1f} us (p95 {r['calcDiff']['p95_us']:.1f}), "
              f"fastest of {args.passes} passes {r['fastest_of_passes']['calc_median_us']:.1f} + "
              f"{r['fastest_of_passes']['calcDiff_median_us']:.1f} us, "
              f"Newton {r['newton_iterations']['median']:.0f} it (mean {r['newton_iterations']['mean']:.1f}); "
              f"NumDiff {r['numdiff_calc_plus_calcDiff']['median_us']:.0f} us"
              + ("" if r["whole_hand"] is None else
                 f"; whole hand ({r['whole_hand']['pairs']} pairs) "
                 f"{r['whole_hand']['calc_plus_calcDiff_median_us']:.1f} us, "
                 f"{r['whole_hand']['ratio_to_fingertips']:.2f}x"))
    nodes = {r["system"]: r["calc_plus_calcDiff_median_us"] for r in report["results"]}
    if "egg" in nodes and "free_sphere" in nodes:
        report["mesh_to_sphere"] = nodes["egg"] / nodes["free_sphere"]
        args.out.write_text(json.dumps(report, indent=2))
        print(f"egg (194-vertex mesh) node / free_sphere node: {report['mesh_to_sphere']:.2f}x")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
