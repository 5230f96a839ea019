"""Each controller's colour and the paper's figures it redraws, as its :class:`~tvadapt.controllers.Family` states them.

The figures (``tvadapt.output``) import only the base layer, so they cannot ask a Family; the controllers' registry
writes each family's colour and figures here as it registers it (``tvadapt`` imports the registry before any
figure module), and the figures read them from here."""

from __future__ import annotations

COLOURS: dict[str, str] = {}  # controller name -> its colour (a controller without one gets a spare colour)
PAPER_FIGURES: dict[str, dict[str, str]] = {}  # controller name -> {kind of figure: the paper's figure it redraws}


def set_style(name: str, colour: str | None, paper_figures) -> None:
    """Record controller ``name``'s colour (None: none of its own) and its ``(kind, figure)`` pairs."""
    COLOURS.pop(name, None)
    if colour is not None:
        COLOURS[name] = colour
    PAPER_FIGURES[name] = dict(paper_figures)


__all__ = ["COLOURS", "PAPER_FIGURES", "set_style"]
