"""The paper's published numbers (Ding & Jia): its result table, the text beside Fig. 3, its step."""

PAPER = {  # paper table (abstract, section V): fuzzy PID -> PSO fuzzy PID
    "fuzzy_pid": {"ITAE": 0.2631, "Ts": 2.301, "OS": 0.1494, "Eu": 7980.0, "Sr": 0.004},
    "pso_fuzzy_pid": {"ITAE": 0.1473, "Ts": 1.613, "OS": 0.01839, "Eu": 7935.0, "Sr": 0.003},
}
PAPER_FIGURE_TEXT = {  # section V-B, the text beside Fig. 3: a second run with Ts and OS only
    "fuzzy_pid": {"Ts": 2.328, "OS": 0.1548},
    "pso_fuzzy_pid": {"Ts": 1.612, "OS": 0.01413},
}
PAPER_STEP, PAPER_STEP_TIME = 1.0, 1.0  # m, s: a unit step at Simulink's default step time
