"""Names shared by every layer: the six parameters, the metrics, the trace fields, the raw metrics' columns."""

PARAMETER_NAMES = ("kp0", "ki0", "kd0", "ke", "kec", "ku")
KP0, KI0, KD0, KE, KEC, KU = range(len(PARAMETER_NAMES))  # their columns in theta (n, 6)

# The kernel's raw metrics (n, conditions, 9), by column: read them by these indices, never by number.
# Sr_soft: Sr with each held sample weighted by how far |u| is into the band [saturation level, u_max], 0..1
RAW_METRICS = ("ITAE", "Ts", "OS", "Eu", "Sr", "diverged", "TV", "stable", "Sr_soft")
ITAE, TS, OS, EU, SR, DIVERGED, TV, STABLE, SR_SOFT = range(len(RAW_METRICS))

METRIC_COLUMNS = ("ITAE", "Ts", "OS", "Eu", "Sr")  # the paper's five
METRIC_NAMES = (*METRIC_COLUMNS, "TV")  # with rudder travel
METRIC_INDICES = {name: RAW_METRICS.index(name) for name in METRIC_NAMES}  # metric name -> raw column

TRACE_FIELDS = ("t", "r", "z", "e", "ec", "u", "kp", "ki", "kd")  # one row per sample of a simulated run
WEIGHT_NAMES = ("itae", "energy", "overshoot", "settling_time", "saturation")  # eq. 7's terms

CONTROLLERS = ("pid", "fuzzy_pid", "pso_fuzzy_pid")  # the compared controllers: plain PID, baseline, tuned
NOMINAL = "nominal_pso_fuzzy_pid"  # a robust run's twin, tuned on the run's own condition only
