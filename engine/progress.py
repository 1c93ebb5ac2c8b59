"""Progress of a run: a bar on a terminal (tqdm), plain periodic log lines otherwise.

Both show simulation time against t_end, dt and what limits it, N, particle-steps per
second and the estimated time left.
"""
from __future__ import annotations

import logging
import sys
import time

log = logging.getLogger("lmcb.run")


class Progress:
    """Report a run's progress; call ``update(sim)`` after every step and ``close()`` at the end."""

    def __init__(self, t0: float, t_end: float, every_s: float, label: str, stream=None, t_leg: float | None = None):
        # t_leg: where this process took the run up (a resumed run); rate and time left are this leg's.
        self.t0, self.t_end = t0, t_end
        self.t_leg = t0 if t_leg is None else t_leg
        self.every_s = every_s
        self.stream = stream if stream is not None else sys.stderr
        self.start = time.perf_counter()
        self.last = self.start
        self.steps0 = None
        self.bar = None
        if getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            # The status goes in the description: tqdm writes its postfix as ", " + postfix, which
            # printed "t=, 4.16/10" with the old "t={postfix}" format.
            self.label = label
            self.bar = tqdm(total=t_end - t0, desc=label, unit="t", file=self.stream, dynamic_ncols=True,
                            bar_format="{desc} {percentage:3.0f}%|{bar}|")

    def update(self, sim) -> None:
        now = time.perf_counter()
        if self.steps0 is None:
            self.steps0 = sim.particle_steps - sim.p.n
        if self.bar is None and now - self.last < self.every_s:
            return
        rate = (sim.particle_steps - self.steps0) / max(now - self.start, 1e-9)
        done = sim.t - self.t_leg
        eta = (now - self.start) * (self.t_end - sim.t) / done if done > 0.0 else float("inf")
        text = (f"{sim.t:.5g}/{self.t_end:.5g} dt={sim.last_dt:.3g} ({sim.dt_limiter}) N={sim.p.n} "
                f"{rate:.3g} particle-steps/s ETA {eta:.0f} s")
        if self.bar is not None:
            self.bar.n = sim.t - self.t0
            self.bar.set_description_str(f"{self.label} t={text}", refresh=False)
            if now - self.last > 0.2:
                self.bar.refresh()
                self.last = now
        else:
            log.info("t = %s", text)
            self.last = now

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
