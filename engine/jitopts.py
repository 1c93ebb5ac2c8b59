"""Compiler options shared by every numba function of the engine.

FASTMATH lets LLVM reassociate floating-point sums, which is what vectorises the neighbour
reductions (the reference benchmarks gain 2.5-3x from it, ../shared/bench/README.md). It omits
the ``nnan`` and ``ninf`` flags on purpose: with them LLVM may assume values are finite and
fold away the NaN and infinity checks that the run's health monitor relies on.

``LMCB_STRICT_FP=1`` compiles IEEE-strict code instead (no reassociation, no fused
multiply-add). Two specialisations of the step then round identically wherever they compute
the same thing, which is what the "an effect that is off does nothing" tests compare bit for
bit. numba's cache does not key on these flags: use a separate ``NUMBA_CACHE_DIR`` for
strict builds (the tests do).
"""
import os

STRICT_FP = os.environ.get("LMCB_STRICT_FP", "0") == "1"
FASTMATH = False if STRICT_FP else {"reassoc", "contract", "arcp", "nsz", "afn", "nnan"}
