"""Compiler options shared by every numba function of the engine.

FASTMATH lets LLVM reassociate floating-point sums, which is what vectorises the neighbour
reductions (the reference benchmarks gain 2.5-3x from it, ../shared/bench/README.md). It omits
three flags on purpose: ``nnan`` and ``ninf``, with which LLVM may assume values are finite and
fold away the NaN and infinity checks the run's health monitor relies on; and ``nsz``, with
which (together with ``reassoc`` and ``contract``) a freshly compiled variant and the same
variant loaded from numba's cache round differently in the last bit (measured on numba 0.68),
which would break bit-for-bit restarts in a new process.

``LMCB_STRICT_FP=1`` compiles IEEE-strict code instead (no reassociation, no fused
multiply-add). Two specialisations of the step then round identically wherever they compute
the same thing, which is what the "an effect that is off does nothing" tests compare bit for
bit. numba's cache does not key on these flags: use a separate ``NUMBA_CACHE_DIR`` for
strict builds (the tests do).

``LMCB_SERIAL_JIT=1`` compiles every ``prange`` loop as a plain loop (``parallel=False``, ``PRANGE``): the
same source and arithmetic, ~40 % less compile time (measured: the step's density and force
loops 6.7 s against 11.3 s), and one thread anyway. ``make test`` uses it, with its own
``NUMBA_CACHE_DIR`` for the same reason as above; ``tests/test_variants.py`` checks that the
parallel build computes what the serial one does. Runs leave it unset.
"""
import os

STRICT_FP = os.environ.get("LMCB_STRICT_FP", "0") == "1"
FASTMATH = False if STRICT_FP else {"reassoc", "contract", "arcp", "afn"}
PARALLEL = os.environ.get("LMCB_SERIAL_JIT", "0") != "1"
#: The options of a function with ``prange`` loops (``@njit(cache=True, **PRANGE)``): parallel, or in the
#: serial build plain loops with the error model numba compiles a parallel loop's body with ("numpy": a
#: division by zero gives inf or nan, which the caller handles, instead of raising ZeroDivisionError).
PRANGE = {"parallel": True} if PARALLEL else {"parallel": False, "error_model": "numpy"}
if not PARALLEL and not os.environ.get("NUMBA_CACHE_DIR"):
    # Without it the serial build would be cached beside the sources, where runs would load it.
    raise RuntimeError("LMCB_SERIAL_JIT=1 needs a NUMBA_CACHE_DIR of its own (numba's cache does not key on "
                       "the build); set one, e.g. NUMBA_CACHE_DIR=.numba_cache_serial")
