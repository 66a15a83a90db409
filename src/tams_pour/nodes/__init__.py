"""Node shells and command-line tools, one module per node, each with ``main()``.

Imported before any node module loads numpy: OpenBLAS's worker threads spin in
``sched_yield`` between calls, and a node that calls small LAPACK routines at 125 Hz (a 4 x 4
inverse) kept one of the two cores busy with them. The nodes' matrices are tiny, so one BLAS
thread loses nothing; a caller's own setting wins.
"""
import os

for _variable in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS'):
    os.environ.setdefault(_variable, '1')
