"""``gcs plan`` and ``gcs export``: no vehicle involved."""
from __future__ import annotations

import os

from .output import EXIT_CHECK, EXIT_OK, _Fail, _Out, _table
from .steps import _plan_doc, _plan_step, _print_plan, _stem


def cmd_plan(args, out: _Out) -> int:
    from ..plots import plot_plan
    from ..workflow import load_scenario, save_plan, with_overrides

    scenario = with_overrides(load_scenario(args.scenario), args.algorithm, args.seed)
    out_dir = args.out or os.path.join("out", _stem(args.scenario))
    plan = _plan_step(out, scenario)
    files = [save_plan(plan, os.path.join(out_dir, "plan.json"), scenario)]
    if plan.vehicles and not args.no_pictures:
        files += plot_plan(scenario, plan, out_dir)
    out.doc.update(_plan_doc(plan), files=files, ok=plan.success)
    _print_plan(out, plan, scenario)
    out.print(f"wrote {len(files)} files to {out_dir}/: " + ", ".join(os.path.basename(f) for f in files))
    if not plan.success:
        raise _Fail(EXIT_CHECK, f"plan failed: {plan.message}")
    return EXIT_OK


def cmd_export(args, out: _Out) -> int:
    from ..workflow import export, load_inputs, parse_formats

    formats = parse_formats(args.format)
    scenario, plan, _ = load_inputs(args.input, args.scenario)
    if plan is None:
        plan = _plan_step(out, scenario)
        if not plan.success:
            raise _Fail(EXIT_CHECK, f"plan failed: {plan.message}")
    missions, files = export(plan, scenario, args.out, formats)
    out.doc.update(ok=True, files=files, items={str(s): len(m) for s, m in missions.items()})
    out.print(_table([[s, len(m)] for s, m in missions.items()], ["UAV", "items"]))
    out.print(f"wrote {len(files)} files to {args.out}/: " + ", ".join(os.path.basename(f) for f in files))
    return EXIT_OK
