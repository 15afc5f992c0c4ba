# Search bounds of the six tuned parameters [lo, hi]: the problem's, whichever optimizer searches it.
kp0: [50.0, 600.0]
ki0: [0.0, 5.0]
kd0: [5.0, 100.0]
ke: [0.1, 10.0]
kec: [0.01, 5.0]
ku: [0.0, 3.0]
