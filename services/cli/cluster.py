"""``swarmevo cluster check``: does every node of a Ray cluster take tasks, with the same swarmevo?"""

from __future__ import annotations

import json
import os

from services.cli.arguments import positive


def register(sub) -> None:
    p = sub.add_parser("cluster", help="the Ray cluster the coordinator evaluates on")
    actions = p.add_subparsers(dest="action", required=True)
    c = actions.add_parser(
        "check",
        help="run a task on every node with CPUs and compare its versions, code and episode bits with this machine's",
    )
    c.add_argument(
        "--address",
        default=os.environ.get("RAY_ADDRESS"),
        metavar="HEAD:PORT",
        help="the head's address (env RAY_ADDRESS); this machine must be a node of that cluster",
    )
    c.add_argument(
        "--node-ip",
        default=os.environ.get("SWARMEVO_RAY_NODE_IP"),
        help="this machine's node address, where Ray cannot tell (env SWARMEVO_RAY_NODE_IP, as the coordinator's)",
    )
    c.add_argument("--timeout", type=positive, default=300, help="seconds to wait for every node (default 300)")
    c.add_argument(
        "--expect-nodes",
        type=positive,
        metavar="N",
        help="the machines that should be there: fewer alive nodes is a problem (one that never joined is not listed)",
    )
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=_cmd_check)


def _cmd_check(args) -> int:
    from services.run.cluster_check import check_cluster
    from services.run.evaluators import connect_ray
    from worker.errors import ConfigError, SwarmEvoError

    if not args.address:
        raise ConfigError("--address", "give the head's address (HEAD:PORT), or set RAY_ADDRESS")

    try:
        connect_ray(address=args.address, node_ip=args.node_ip)
    except Exception as exc:  # a wrong token, no head there, no Ray node on this machine: one line
        lines = [line for line in str(exc).splitlines() if line.strip()] or [type(exc).__name__]
        raise SwarmEvoError(f"cannot join the Ray cluster at {args.address}: {lines[0]}") from None
    reference, reports = check_cluster(timeout=args.timeout)
    alive = [r for r in reports if r.problem != "dead"]
    takers = [r for r in alive if r.cpus >= 1]
    cluster_problems = []  # of the cluster as a whole, beside each node's own
    if not takers:
        cluster_problems.append("no node has CPUs for evaluations")
    if args.expect_nodes and len(alive) < args.expect_nodes:
        cluster_problems.append(f"{len(alive)} nodes alive, {args.expect_nodes} expected: a machine has not joined")
    problems = [f"{r.address}: {r.problem}" for r in reports if r.problem] + cluster_problems
    if args.json:
        print(json.dumps({"here": reference, "nodes": [r.as_dict() for r in reports], "problems": problems}))
        return 1 if problems else 0
    print(
        f"{len(alive)} nodes alive, {sum(r.cpus for r in takers):.0f} CPUs for evaluations; here: swarmevo "
        f"{reference['swarmevo']}, Python {reference['python']}, numpy {reference['numpy']}, code "
        f"{reference['code']}, episodes {reference['episodes']}"
    )
    for r in reports:
        if r.problem:
            print(f"  {r.address:<15} {r.cpus:3.0f} CPUs  PROBLEM: {r.problem}")
        elif r.cpus < 1:
            print(f"  {r.address:<15} no CPUs: takes no evaluations (a driver's node)")
        else:
            a = r.answer or {}
            print(f"  {r.address:<15} {r.cpus:3.0f} CPUs  {a['host']:<20} {a['us_per_step']:7.1f} µs/step  ok")
    for line in cluster_problems:
        print(f"PROBLEM: {line}")
    return 1 if problems else 0
