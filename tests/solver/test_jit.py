"""The guard of the kernels' cached machine code (solver.compiled.jit)."""

from __future__ import annotations


def test_changed_kernel_source_clears_the_cached_machine_code(tmp_path):
    """numba tracks only a function's own file: the guard drops every kernel cache file when any
    kernel source changes, and keeps them while none does."""
    from rotbeam_env.solver.compiled.jit import KERNEL_SOURCES, guard_cache

    for name in KERNEL_SOURCES:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(f"# {name}\n")
    guard_cache(tmp_path)
    stale = [
        tmp_path / "solver/compiled/__pycache__/step._step-1.py311.nbi",
        tmp_path / "envs/__pycache__/kernels.observe-2.py311.1.nbc",
    ]
    for f in stale:
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_bytes(b"machine code")
    guard_cache(tmp_path)  # sources unchanged: kept
    assert all(f.exists() for f in stale)
    (tmp_path / "solver/compiled/model.py").write_text("# a changed helper\n")
    guard_cache(tmp_path)
    assert not any(f.exists() for f in stale)
    assert (tmp_path / "__pycache__" / "rotbeam_kernels.fingerprint").exists()
