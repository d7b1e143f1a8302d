"""components.plan_cache: a kept plan is the fresh plan float for float; any change of a setting, of t_start
or of the code is another key; a bad entry or an unwritable folder costs a plan, never a run."""
import dataclasses
import hashlib
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components import plan_cache
from components.closed_loop import Reference
from components.kinematics import WorkspaceError
from components.limits import UNLIMITED
from components.parameters import RobotParameters
from components.plan_cache import cached_plan, load_entry, plan_key, prune
from components.planner import PlannerSettings

COMPONENTS = Path(plan_cache.__file__).resolve().parent

#: settings whose plans take each way through PlannerSettings.plan_with_report
CASES = {
    "star": PlannerSettings(),
    "cartesian": PlannerSettings(mode="cartesian"),
    "paper_ends_from_0.25_s": PlannerSettings(ends="paper"),
    "path_tolerance": PlannerSettings(path_tolerance=1e-4),
    "scaled_to_a_velocity_limit": PlannerSettings(limits="scale", max_velocity=(1.0, 1.0, 1.0)),
    "checked_limits_with_payload": PlannerSettings(max_torque=(5.0, 5.0, 5.0), robot=RobotParameters(payload=0.1)),
    "time_optimal": PlannerSettings(timing="time_optimal", max_velocity=(2.0, 2.0, 2.0),
                                    max_acceleration=(20.0, 20.0, 20.0), max_torque=(1.2, 1.2, 1.2)),
}
#: a valid other value of every setting
OTHER = {"waypoints": "0,0,-0.45;0.05,0,-0.45;0.05,0.05,-0.45", "speed": 0.09, "acceleration": 1.1,
         "samples_per_segment": 11, "mode": "cartesian", "ends": "paper", "feedforward": "none",
         "path_tolerance": 1e-4, "limits": "scale", "timing": "time_optimal", "sample_time": 1e-3,
         "max_velocity": (5.0, UNLIMITED, UNLIMITED), "max_acceleration": (UNLIMITED, 50.0, UNLIMITED),
         "max_jerk": (UNLIMITED, UNLIMITED, 1e4), "max_torque": (2.0, 2.0, 2.0),
         "robot": RobotParameters(payload=0.05)}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache folder; returns its plans/ folder."""
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache" / "plans"


@pytest.fixture
def planned(monkeypatch):
    """Counts the plans made (PlannerSettings.plan_with_report calls, which still plan)."""
    calls = []
    plan = PlannerSettings.plan_with_report

    def counted(self, t_start=0.0):
        calls.append(self)
        return plan(self, t_start)
    monkeypatch.setattr(PlannerSettings, "plan_with_report", counted)
    return calls


def assert_same(a, b, where="plan"):
    """a and b are the same value, float for float: each dataclass field, array (dtype, shape, bytes), item."""
    assert type(a) is type(b), where
    if isinstance(a, Reference):
        for name in ("params", "cartesian", "joint", "mode", "feedforward"):
            assert_same(getattr(a, name), getattr(b, name), f"{where}.{name}")
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert (a.dtype, a.shape, a.tobytes()) == (b.dtype, b.shape, b.tobytes()), where
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert repr(a) == repr(b), where        # repr: -0.0 is not 0.0, and NaN is NaN


def assert_evaluates_the_same(ours: Reference, fresh: Reference):
    """Every evaluation a run makes, at many times inside, at and outside the plan."""
    joint = fresh.joint if fresh.joint is not None else fresh.cartesian
    start, end = joint.t_start, joint.t_end
    times = np.concatenate([np.linspace(start - 0.5, end + 0.5, 997), [start, end], start + 5e-4 * np.arange(400)])
    for t in times.tolist():
        assert_same(ours.lists(t), fresh.lists(t), f"lists({t!r})")
        if fresh.joint is not None:
            assert_same(ours.joint.evaluate(t), fresh.joint.evaluate(t), f"evaluate({t!r})")
    if fresh.samplable:
        assert ours.sample(times).tobytes() == fresh.sample(times).tobytes()
        assert ours.joint.evaluate_many(times).tobytes() == fresh.joint.evaluate_many(times).tobytes()
    if hasattr(fresh.joint, "spline"):          # the scipy spline, made again from the kept knots
        inside = np.linspace(start, end, 501)
        for order in range(4):
            assert ours.joint.derivatives(inside, order).tobytes() == fresh.joint.derivatives(inside, order).tobytes()


@pytest.mark.parametrize("name", list(CASES))
def test_a_kept_plan_is_the_fresh_plan_bit_for_bit(cache, planned, name):
    settings = CASES[name]
    t_start = 0.25 if "0.25" in name else 0.0
    fresh = settings.plan_with_report(t_start)
    made = cached_plan(settings, t_start)               # a miss: planned and kept
    assert len(planned) == 2 and len(list(cache.glob("*.plan"))) == 1
    kept = cached_plan(PlannerSettings(**{f.name: getattr(settings, f.name)
                                          for f in dataclasses.fields(settings)}), t_start)   # equal settings: a hit
    assert len(planned) == 2, "the second call planned again"
    assert kept[0] is not made[0]
    for ours in (made, kept):
        assert_same(ours[1], fresh[1], "report")
        assert ours[1] == fresh[1]
        assert_same(ours[0], fresh[0], "reference")
        assert_evaluates_the_same(ours[0], fresh[0])


def test_every_setting_robot_parameter_and_t_start_is_in_the_key(cache, planned):
    base = PlannerSettings()
    assert set(OTHER) == {f.name for f in dataclasses.fields(PlannerSettings)}, "a setting without a test value"
    keys = {plan_key(base, 0.0)}
    for name, value in OTHER.items():
        keys.add(plan_key(dataclasses.replace(base, **{name: value}), 0.0))
    for f in dataclasses.fields(RobotParameters):
        value = "uniform_rod" if f.name == "passive_link_split" else getattr(base.robot, f.name) * 1.001 + 1e-3
        keys.add(plan_key(dataclasses.replace(base, robot=dataclasses.replace(base.robot, **{f.name: value})), 0.0))
    keys.update(plan_key(base, t) for t in (0.5, -0.0, 1e-17, 0))      # -0.0 and 0 (an int) are not 0.0
    assert len(keys) == 1 + len(OTHER) + len(dataclasses.fields(RobotParameters)) + 4
    assert plan_key(PlannerSettings(), 0.0) == plan_key(base, 0.0)
    assert plan_key(dataclasses.replace(base, speed=0.08 + 1e-18), 0.0) == plan_key(base, 0.0)   # the same float

    cached_plan(base, 0.0)
    other = cached_plan(dataclasses.replace(base, speed=0.09), 0.0)        # a miss: planned, its own entry
    assert len(planned) == 2 and len(list(cache.glob("*.plan"))) == 2
    assert_same(other[0], dataclasses.replace(base, speed=0.09).plan_with_report(0.0)[0])
    later = cached_plan(base, 0.5)
    assert len(planned) == 4 and later[0].joint.t_start == 0.5


def _copy_of_components(where: Path, name: str) -> Path:
    package = where / name
    package.mkdir(parents=True)
    for path in COMPONENTS.glob("*.py"):
        shutil.copy(path, package / path.name)
    return package


def _key_in(path: Path, package: str) -> str:
    code = (f"import sys; sys.path.insert(0, {str(path)!r}); from {package}.plan_cache import plan_key; "
            f"from {package}.planner import PlannerSettings; print(plan_key(PlannerSettings(), 0.0))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()


def test_the_code_is_in_the_key(tmp_path):
    """Another package name (an FMU's private copy), or a changed module text, is another key."""
    package = _copy_of_components(tmp_path / "a", "components")
    same = _key_in(tmp_path / "a", "components")
    assert same == plan_key(PlannerSettings(), 0.0)
    _copy_of_components(tmp_path / "b", "deltacosim_copy")
    renamed = _key_in(tmp_path / "b", "deltacosim_copy")
    with open(package / "stepping.py", "a") as fh:
        fh.write("# a comment changes nothing a plan computes, and is still another key\n")
    edited = _key_in(tmp_path / "a", "components")
    assert len({same, renamed, edited}) == 3


def test_a_bad_entry_is_planned_again_and_written_anew(cache, planned, tmp_path):
    settings = PlannerSettings()
    fresh = settings.plan_with_report(0.0)
    cached_plan(settings)
    entry, = cache.glob("*.plan")
    good = entry.read_bytes()
    marker = tmp_path / "ran"

    class Evil:
        def __reduce__(self):
            return os.system, (f"touch {marker}",)
    evil = pickle.dumps(Evil())
    outsider = pickle.dumps((fresh[0], fresh[1], os.getcwd))
    payload = len(plan_cache.FORMAT) + 32 + 100
    for bad in (b"", good[:len(good) // 2], good[:-1], good[:40] + bytes([good[40] ^ 1]) + good[41:],
                good[:payload] + bytes([good[payload] ^ 1]) + good[payload + 1:],
                b"not a plan" + good[10:],
                plan_cache.FORMAT + hashlib.sha256(evil).digest() + evil,     # a sound entry, not ours
                plan_cache.FORMAT + hashlib.sha256(outsider).digest() + outsider):
        entry.write_bytes(bad)
        assert load_entry(entry) is None
        calls = len(planned)
        ours = cached_plan(settings)
        assert len(planned) == calls + 1
        assert_same(ours[0], fresh[0])
        assert_same(ours[1], fresh[1])
        assert not marker.exists(), "the entry ran code"
        assert load_entry(entry) is not None and entry.read_bytes() == good
    assert not [p for p in cache.iterdir() if p.suffix != ".plan"], "a temporary file was left"


def test_an_unwritable_folder_still_plans(tmp_path, monkeypatch, planned):
    blocked = tmp_path / "a_file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(blocked))
    fresh = PlannerSettings().plan_with_report(0.0)
    for _ in range(2):
        ours = cached_plan(PlannerSettings())
        assert_same(ours[0], fresh[0])
        assert_same(ours[1], fresh[1])
    assert len(planned) == 3 and blocked.read_text() == "not a folder"


def test_the_folder_rule(tmp_path, monkeypatch):
    monkeypatch.setenv("DELTA_COSIM_CACHE", str(tmp_path / "ours"))
    assert plan_cache.folder() == tmp_path / "ours" / "plans"
    monkeypatch.delenv("DELTA_COSIM_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert plan_cache.folder() == tmp_path / "xdg" / "delta-cosim" / "plans"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert plan_cache.folder() == tmp_path / "home" / ".cache" / "delta-cosim" / "plans"


def test_a_planning_error_is_raised_and_not_kept(cache):
    far = PlannerSettings(waypoints="0,0,-0.45;2,0,-0.45")
    for _ in range(2):
        with pytest.raises(WorkspaceError, match="out of reach"):
            cached_plan(far)
    assert not cache.exists() or not list(cache.iterdir())
    with pytest.raises(ValueError, match="t_start=nan"):
        cached_plan(PlannerSettings(), float("nan"))


def test_the_folder_is_kept_to_the_newest_entries(cache):
    cache.mkdir(parents=True)
    old = []
    for i in range(plan_cache.KEEP_PLANS + 5):
        path = cache / f"{i:064x}.plan"
        path.write_bytes(b"old")
        os.utime(path, (1e9 + i, 1e9 + i))
        old.append(path)
    stale, running = cache / ".stale.tmp", cache / ".running.tmp"
    stale.write_bytes(b"")
    os.utime(stale, (1e9, 1e9))
    running.write_bytes(b"")
    cached_plan(PlannerSettings())
    left = sorted(p.name for p in cache.glob("*.plan"))
    assert len(left) == plan_cache.KEEP_PLANS
    assert plan_key(PlannerSettings(), 0.0) + ".plan" in left
    assert [p for p in old if not p.exists()] == old[:6]                  # the least recently used went
    assert not stale.exists() and running.exists()
    new = cache / (plan_key(PlannerSettings(), 0.0) + ".plan")
    os.utime(new, (1e9 - 1, 1e9 - 1))          # the oldest now, until a hit uses it
    cached_plan(PlannerSettings())
    prune(cache, keep=3)
    assert len(list(cache.glob("*.plan"))) == 3
    assert sorted(cache.glob("*.plan")) == sorted([new, old[-1], old[-2]])   # the hit counted as a use


def test_no_scipy_is_imported_by_the_planner_modules_or_a_kept_plan(cache):
    cached_plan(PlannerSettings())
    code = ("import sys; import components.planner, components.plan_cache, components.path_tolerance; "
            "import components.joint_spline as js; print('scipy' in sys.modules); "
            "reference, report = components.plan_cache.cached_plan(components.planner.PlannerSettings()); "
            "reference.lists(1.0); reference.sample([1.0, 2.0]); print('scipy' in sys.modules); "
            "print(type(reference.joint.spline).__name__, 'scipy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "DELTA_COSIM_CACHE": str(cache.parent)}).stdout.split()
    assert out == ["False", "False", "BSpline", "True"]
