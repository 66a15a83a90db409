"""Every numba kernel of a module against its own source run by the interpreter (``py_func``),
on the arguments a real workload gives it.

movement_primitives checks its Cython against its Python; a numba kernel's Python is its own
source, so what is checked here is what compiling changes: typing (integer division and
overflow, float32 slips), inlining, ``prange`` chunks racing on shared output, and a kernel
reading memory it should not. :func:`recorded` patches every kernel of the modules with a
recorder (the compiled kernel still runs), so a workload yields each kernel's real arguments;
:func:`check_calls` runs each recorded call compiled and interpreted on copies of them and
compares what each returns and writes into its arguments. The interpreted callers call their
inner kernels through the module (patched), so the inner kernels are recorded too.
"""
from __future__ import annotations

import contextlib
import copy

import numpy as np
from numba.core.registry import CPUDispatcher


def kernels_of(module) -> dict[str, CPUDispatcher]:
    return {name: value for name, value in vars(module).items()
            if isinstance(value, CPUDispatcher)}


@contextlib.contextmanager
def recorded(modules, per_kernel: int = 3):
    """Within: every kernel of ``modules`` records its first ``per_kernel`` calls' arguments
    (copies) into the yielded dict (module.name -> [args])."""
    calls: dict[str, list] = {}
    saved = []
    for module in modules:
        for name, kernel in kernels_of(module).items():
            key = f'{module.__name__}.{name}'
            calls.setdefault(key, [])

            def recorder(*args, _kernel=kernel, _key=key):
                if len(calls[_key]) < per_kernel:
                    calls[_key].append(copy.deepcopy(args))
                return _kernel(*args)

            recorder.kernel = kernel
            saved.append((module, name, kernel))
            setattr(module, name, recorder)
    try:
        yield calls
    finally:
        for module, name, kernel in saved:
            setattr(module, name, kernel)


def _same(a, b, where: str) -> None:
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f'{where}[{i}]')
    elif isinstance(a, np.ndarray):
        assert a.shape == b.shape and a.dtype == b.dtype, (where, a.shape, b.shape)
        if a.dtype.kind in 'fc':
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, equal_nan=True,
                                       err_msg=where)
        else:
            np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, float):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-12, equal_nan=True, err_msg=where)
    else:
        assert a == b, (where, a, b)


def check_calls(modules, calls: dict[str, list]) -> list[str]:
    """Each recorded call, compiled and interpreted (on copies): the same results and the
    same arguments after (in-place outputs). Returns the kernels checked; the interpreted
    runs record the inner kernels' calls into ``calls`` as they go."""
    by_key = {f'{m.__name__}.{name}': kernel
              for m in modules for name, kernel in kernels_of(m).items()}
    checked = []
    pending = list(by_key)
    with recorded(modules) as inner:
        while pending:
            key = pending.pop(0)
            kernel = getattr(by_key[key], 'kernel', by_key[key])
            for i, args in enumerate(calls.get(key, []) + inner.get(key, [])):
                compiled_args, python_args = copy.deepcopy(args), copy.deepcopy(args)
                out = kernel(*compiled_args)
                ref = kernel.py_func(*python_args)
                _same(out, ref, f'{key} call {i}: result')
                for j, (x, y) in enumerate(zip(compiled_args, python_args)):
                    _same(x, y, f'{key} call {i}: argument {j} after')
            if calls.get(key) or inner.get(key):
                checked.append(key)
            # inner kernels first seen in this interpreted run come back for their turn
            for other in by_key:
                if other not in checked and other not in pending and inner.get(other):
                    pending.append(other)
    return checked


def assert_every_kernel_checked(modules, workload, *args) -> None:
    """Run ``workload(*args)`` once to have every kernel compiled (or loaded from the cache)
    before any is patched, then again recorded; check every recorded call, and that every
    kernel of ``modules`` was among them."""
    workload(*args)
    with recorded(modules) as calls:
        workload(*args)
    checked = check_calls(modules, calls)
    every = {f'{m.__name__}.{name}' for m in modules for name in kernels_of(m)}
    assert set(checked) == every, f'not exercised: {sorted(every - set(checked))}'
