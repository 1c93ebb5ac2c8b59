"""Compiler options shared by every numba function of the engine.

FASTMATH lets LLVM reassociate floating-point sums, which is what vectorises the neighbour
reductions (the reference benchmarks gain 2.5-3x from it, ../shared/bench/README.md). It omits
the ``nnan`` and ``ninf`` flags on purpose: with them LLVM may assume values are finite and
fold away the NaN and infinity checks that the run's health monitor relies on.
"""
FASTMATH = {"reassoc", "contract", "arcp", "nsz", "afn"}
