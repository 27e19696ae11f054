"""``sliding-force paper``: the paper's wall task, its Figs. 1-3, ``trajectory.csv`` and ``metrics.json``.

The run is the shipped ``paper`` recipe (``urdf/paper.toml``)
with the command line's overrides.
"""

from __future__ import annotations

from .common import SWITCHING_CHOICES, add_recipe_options, overrides_from_args, positive, print_summary, run_recipe

__all__ = ["register", "run", "positive", "print_summary", "SWITCHING_CHOICES"]

#: The sub-command this module adds and the line `sliding-force --help` shows for each.
SUMMARY = {
    "paper": "reproduce the paper's wall task (Figs. 1-3)",
}


def register(sub) -> None:
    """Add ``sliding-force paper`` to the sub-command parsers."""
    from ..recipe import Recipe

    p = sub.add_parser("paper", help=SUMMARY["paper"],
                       description="Reproduce the paper's wall task (the shipped 'paper' recipe): Figs. 1-3, "
                                   "trajectory.csv, metrics.json, recipe.toml.")
    add_recipe_options(p, Recipe.from_file("paper"), where="the paper's")
    p.set_defaults(func=run)


def run(args) -> int:
    from ..recipe import Recipe

    recipe = Recipe.from_file("paper").with_overrides(overrides_from_args(args))
    return run_recipe(recipe, args)
