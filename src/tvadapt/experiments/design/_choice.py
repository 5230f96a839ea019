"""T, p, r and the boundary rule, by the study's recommendation (docs/recommendation.md, "A procedure").

- **T = one sample**: the error grows with T for every rule on the paper's scenarios, and beyond
  w0 T ~ 2 the gains rule has no design for r = 3 (step 3);
- **r = 3**: each order buys about w0 / omega_d while the disturbance is slower than the loop
  (step 2: single link 38x and two-link 6x over r = 1); where the scenario states no disturbance
  the polynomial absorbs the model error, and r = 3 under ``hold`` was the study's best there
  (the filling arm, step 5);
- **the rule**: ``recentre`` with a real disturbance to predict and no delay (what makes the
  polynomial an r-fold integrator at T = one sample); ``smooth`` under computation delay (the
  delayed twin's best, with smaller V jumps); ``hold`` without a stated disturbance (step 5);
- **p = 2 for a time-varying parameter, p = 1 for a constant one**, except under ``hold``, where
  p = 1 (step 4 and the filling-arm table): with the robust term on, p = 2 keeps the residue rate
  (7) at c_2 T instead of the whole sup|phi'| (docs/tuning.md: p = 1 made an 8 N m robust term
  that chatters under delay).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Choice:
    N: int  # T in samples
    r: int
    reset: str
    order: dict  # parameter -> p
    why: str

    def describe(self, Ts: float) -> str:
        p = ", ".join(f"{k} = {v}" for k, v in self.order.items()) or "none"
        return f"T = {self.N} sample(s) ({self.N * Ts:g} s), p: {p}, r = {self.r}, boundary rule {self.reset!r}"


def choose(know) -> Choice:
    disturbed = any(d[0] > 0 for d in know.dist)
    if not disturbed:
        reset, why = "hold", "no disturbance is stated: the polynomial absorbs the model error, where hold with r = 3 was the study's best"
    elif know.delay > 0:
        reset, why = "smooth", "a disturbance to predict under computation delay: smooth was the delayed twin's best rule"
    else:
        reset, why = "recentre", "a disturbance to predict, no delay: recentre at T = one sample makes the polynomial an r-fold integrator"
    order = {k: (2 if k in know.varying and reset != "hold" else 1) for k in know.model.parameter_names}
    return Choice(N=1, r=3, reset=reset, order=order, why=why)
