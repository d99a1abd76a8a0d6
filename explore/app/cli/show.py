"""The commands that show the library: ``explore plan show``, ``explore skills list`` and
``explore skills show``."""
from __future__ import annotations

import argparse

from explore.app.cli.output import _print_json
from explore.errors import ConfigError


def _cmd_plan_show(args: argparse.Namespace) -> int:
    from planner import load_plan  # deferred: heavy (the planner's numba kernels), loaded only for this command

    # deferred: heavy (the planner's numba kernels), loaded only for this command
    from planner.display import plan_dict, render_dot, render_unicode
    from skills.library import SkillLibrary  # deferred: heavy (the skills' numba kernels), loaded only for this command

    plan = load_plan(args.plan, SkillLibrary.default())
    if args.json:
        _print_json(plan_dict(plan))
    else:
        print(render_dot(plan) if args.dot else render_unicode(plan))
    return 0


def _cmd_skills_list(args: argparse.Namespace) -> int:
    # deferred: heavy (the skills' numba kernels), loaded only for this command
    from skills.library import SkillLibrary, list_skills

    if args.json:  # every skill as `explore skills show NAME --json` describes it
        library = SkillLibrary.default()
        _print_json([library.describe(n) for n in library.names()])
    else:
        print(list_skills())
    return 0


def _cmd_skills_show(args: argparse.Namespace) -> int:
    from skills.library import show_skill  # deferred: heavy (the skills' numba kernels), loaded only for this command

    if not args.name:
        raise ConfigError("'explore skills show' needs a skill name")
    print(show_skill(args.name, as_json=args.json))
    return 0
