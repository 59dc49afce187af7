"""The switch to the reference paths, and the first compile: one line, once, then the cache."""

from __future__ import annotations

import sys
import textwrap

from soadwa_cli import accel, warmup


def test_reference_switch(monkeypatch):
    monkeypatch.delenv(accel.REFERENCE_ENV, raising=False)
    assert accel.loop_compiled() and accel.numba_available()
    for value in ("1", "yes", "true"):
        monkeypatch.setenv(accel.REFERENCE_ENV, value)
        assert accel.reference_forced() and not accel.loop_compiled() and not accel.use_compiled(10 ** 9)
        assert not accel.compile_pending() and warmup.warm_up(lambda line: None) is False
    for value in ("", "0", "no"):
        monkeypatch.setenv(accel.REFERENCE_ENV, value)
        assert not accel.reference_forced()


def test_first_compile_says_so_once_then_loads_the_cache(tmp_path, monkeypatch):
    """A kernel module with nothing cached: warm_up says it compiles (one line) and compiles it in
    this process; the next call finds the cache, says nothing and compiles nothing."""
    (tmp_path / "tiny_kernel.py").write_text(textwrap.dedent("""\
        from numba import njit

        @njit(cache=True)
        def twice(x):
            return 2 * x
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv(accel.REFERENCE_ENV, raising=False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(accel, "KERNEL_MODULES", ("tiny_kernel",))

    calls = []
    monkeypatch.setattr(warmup, "GROUPS", ("tiny",))
    monkeypatch.setattr(warmup, "run", lambda group: calls.append(sys.modules.setdefault(
        "tiny_kernel", __import__("tiny_kernel")).twice(21)))
    assert accel.compile_pending()
    lines = []
    assert warmup.warm_up(lines.append, workers=1) is True
    assert calls == [42] and len(lines) == 1 and "compiling" in lines[0] and "once" in lines[0]
    assert list((tmp_path / "__pycache__").glob("tiny_kernel.twice-*.nbi"))
    assert not accel.compile_pending()
    assert warmup.warm_up(lines.append, workers=1) is False and len(lines) == 1 and calls == [42]


def test_an_index_numba_would_not_load_is_not_a_cache(tmp_path, monkeypatch):
    """An index written for an older source (the file edited since) is stale: numba compiles again,
    so the module counts as not cached. Without numba's internals the check falls back to finding
    an index in numba's folders, as named by numba 0.68, which cannot tell a stale one."""
    from numba.core import caching, config

    (tmp_path / "stale_kernel.py").write_text("from numba import njit\n\n\n@njit(cache=True)\n"
                                              "def thrice(x):\n    return 3 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    config.reload_config()
    import stale_kernel

    assert stale_kernel.thrice(2) == 6 and accel._module_cached("stale_kernel")
    source = accel._kernel_source("stale_kernel")
    with open(source, "a") as f:
        f.write("# edited\n")
    assert accel._cached_by_numba(source) is False and not accel._module_cached("stale_kernel")
    assert accel._cached_by_hand(source)  # the stale index is still there
    monkeypatch.delattr(caching, "CompileResultCacheImpl")
    assert accel._cached_by_numba(source) is None and accel._module_cached("stale_kernel")


def test_every_kernel_module_is_listed():
    """accel.KERNEL_MODULES names every *_kernel module of the package (a new one must be warmed up)."""
    from pathlib import Path

    root = Path(accel.__file__).parent
    found = {".".join(("soadwa_cli",) + p.relative_to(root).with_suffix("").parts)
             for p in root.rglob("*_kernel.py")}
    assert found == set(accel.KERNEL_MODULES)


def test_kernels_are_loaded_before_a_trial_times_anything(monkeypatch):
    """run_trial loads every kernel group before the first planner runs, so no trial's measured
    planning time includes a kernel's first call in a process (which a cached plan would carry
    into every trial of its worker); once loaded, loading again does nothing."""

    from soadwa_cli.experiments import runner
    from soadwa_cli.experiments.config import load_config
    from soadwa_cli.sim import scenario

    monkeypatch.setattr(scenario, "CACHE", scenario.ScenarioCache())  # nothing planned yet in this process
    events = []
    real_load, real_plan = warmup.load_kernels, scenario.plan_global
    monkeypatch.setattr(warmup, "load_kernels", lambda *groups: (events.append("load"), real_load(*groups)))
    monkeypatch.setattr(scenario, "plan_global", lambda *a, **k: (events.append("plan"), real_plan(*a, **k))[1])
    cfg = load_config("table3_ablation_astar")
    runner.run_trial(cfg, runner.TrialKey(0, 0))
    assert events and events[0] == "load" and "plan" in events
    groups = runner.kernel_groups(cfg)  # every group but nav2's planners, which this config does not use
    assert "nav2" not in groups and set(groups) == set(warmup.GROUPS) - {"nav2"}
    assert all(warmup.loaded(group) for group in groups)
    monkeypatch.setattr(warmup, "run", lambda group: (_ for _ in ()).throw(AssertionError(group)))
    real_load(groups)  # everything loaded: runs nothing


def test_a_kernel_module_another_thread_is_importing_is_not_loaded(monkeypatch):
    """A threaded executor's first trials load the kernels at once: one thread may find a kernel
    module in sys.modules before its kernels exist (a Dask worker raised AttributeError there)."""
    import types


    module, _ = warmup.PROBES["closed_loop"]
    monkeypatch.setitem(sys.modules, module, types.ModuleType(module))  # as while it is imported
    assert warmup.loaded("closed_loop") is False
