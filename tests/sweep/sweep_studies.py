"""Small sweeps of the built-in PUMA 560 and of the planar arm, shared by the sweep tests.

A plain module, not ``conftest``: a ``from conftest import`` finds whichever conftest
module was imported first (tests/simulate has one too), so it broke when the sweep tests
ran after another folder's."""

from pathlib import Path

from dfl.study import builtin_study_path, parse_study

ROOT = Path(__file__).resolve().parents[2]
PUMA = builtin_study_path("puma560")
PLANAR2 = ROOT / "examples" / "planar2" / "study.toml"

#: A small Monte Carlo: 2 x 2 grid points x 4 draws = 16 runs of 0.5 s.
SMALL = '''
[sweep]
seed = 7
runs = 4
[sweep.grid]
"simulation.method" = ["tustin", "backward"]
"simulation.delay_samples" = [0, 1]
[sweep.random]
"simulation.mismatch.mass_scale" = { uniform = [0.8, 1.2] }
"simulation.mismatch.payload_kg" = { uniform = [0.0, 5.0] }
"simulation.mismatch.km_scale" = { normal = [1.0, 0.05], clip = [0.8, 1.2] }
"simulation.mismatch.R_scale" = { loguniform = [0.9, 1.1], per_joint = false }
'''


def sweep_study(sweep: str = SMALL, base: Path = PUMA, duration_s: float | None = 0.5, replace=()):
    """``base``'s study text with a ``[sweep]`` section (and a shorter [simulation] duration)."""
    text = base.read_text()
    for old, new in replace:
        assert old in text
        text = text.replace(old, new)
    if duration_s is not None:
        assert "duration_s = 2.0" in text
        text = text.replace("duration_s = 2.0", f"duration_s = {duration_s}", 1)
    return parse_study(text + sweep, base.parent, f"{base.name} + test sweep")


class TypeSpy:
    """Records the numba argument types of each call of ``module.name`` under the current ``caller``
    (``"api"`` first, then what the test sets): numba compiles one specialization per tuple of
    argument types (dtype, dimensions, layout and read-only flag included)."""

    def __init__(self, monkeypatch, module, name: str):
        from numba import typeof

        real = getattr(module, name)
        self.types: dict[str, set] = {"api": set(), "sweep": set()}
        self.caller = "api"

        def spy(*args):
            self.types[self.caller].add(tuple(typeof(a) for a in args))
            return real(*args)

        monkeypatch.setattr(module, name, spy)
