"""The ``aerotow`` typer app: every command group registered in one place, one style.

Each group lives in its own module (``*_cmd.py``) and adds its commands with ``register(app)``;
those modules import typer and rich only, so building the app for ``--help`` loads no numerical
library."""

from __future__ import annotations

import typer

from aerotow.cli import (
    campaign_cmd,
    demo_cmd,
    plan_cmd,
    replay_cmd,
    sim_cmd,
    statics_cmd,
    workspace_cmd,
)

app = typer.Typer(
    help="Cooperative aerial manipulation and transport with cable-suspended payloads.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

# the order of --help's list: the statics' problems and the valid set, simulation, the paper's
# demo, replay and reports, campaigns, planning
statics_cmd.register(app)
workspace_cmd.register(app)
sim_cmd.register(app)
demo_cmd.register(app)
replay_cmd.register(app)
campaign_cmd.register(app)
plan_cmd.register(app)
