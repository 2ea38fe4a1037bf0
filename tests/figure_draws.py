"""A test helper: count matplotlib's figure draws (each renderer's class name, in order), for the
tests that hold a save to one draw per file (test_figure_save.py, test_newcomer.py)."""

from matplotlib.figure import Figure


def count_draws(monkeypatch) -> list:
    """The list every later ``Figure.draw`` appends its renderer's class name to (undone with
    ``monkeypatch``)."""
    draws = []
    real_draw = Figure.draw

    def counted(self, renderer):
        draws.append(type(renderer).__name__)
        return real_draw(self, renderer)

    monkeypatch.setattr(Figure, "draw", counted)
    return draws
