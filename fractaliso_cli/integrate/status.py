"""Status of one trajectory, as the kernels and the phase analysis report it (0 is success).

The kernels set 0-3; the phase analysis sets 4-6 after a kernel (:mod:`..analysis.phase`).
"""

OK, ESCAPED, STEP_UNDERFLOW, MAX_STEPS = 0, 1, 2, 3
ZERO_AVERAGE = 4  # the Fourier average vanished (e.g. started at a fixed point)
NONFINITE_INPUT = 5  # the initial condition has a NaN or infinite coordinate
NONFINITE_AVERAGE = 6  # the average came out NaN or infinite

STATUS_NAMES = {OK: "ok", ESCAPED: "escaped", STEP_UNDERFLOW: "step_underflow",
                MAX_STEPS: "max_steps", ZERO_AVERAGE: "zero_average",
                NONFINITE_INPUT: "nonfinite_input", NONFINITE_AVERAGE: "nonfinite_average"}
"""Status code -> its name in result files."""

STATUS_TEXT = {ESCAPED: "escaped the domain", STEP_UNDERFLOW: "hit a step-size underflow",
               MAX_STEPS: "hit the step limit", ZERO_AVERAGE: "had a zero Fourier average",
               NONFINITE_INPUT: "started at a non-finite point",
               NONFINITE_AVERAGE: "had a non-finite Fourier average"}
"""What each failure status says in a run's summary (the trajectory ...)."""
