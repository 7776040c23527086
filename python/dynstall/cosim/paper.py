"""The values Laxman & Venkatesan (2007) report in Section III.B, as data: Tables 1–3
(frequency in Hz → magnitude; heave in m, torsion in rad) and the Lyapunov exponents of
Fig. 19. Used to compare against and in tests; "—" entries of the tables are absent keys."""

#: Table 1: uncoupled heave response, 0 % offset.
TABLE1_HEAVE_M = {
    "quasi_steady": {3.64: 0.23, 7.27: 0.05},
    "modified": {3.64: 0.77, 7.27: 0.11},
}

#: Table 2: uncoupled torsional response, 0 % offset.
TABLE2_TORSION_RAD = {
    "quasi_steady": {3.64: 0.008, 7.27: 0.005, 10.90: 0.001},
    "modified": {3.64: 0.048, 7.27: 0.028, 10.90: 0.021, 14.53: 0.014, 18.20: 0.005},
}

#: Table 3 (modified model): heave and torsion by centre-of-mass offset (fraction of chord).
#: Read from the text of the source, where rows with a sub- or non-harmonic frequency carry
#: one extra cell in the torsion half; the cells are assigned so that the 0 % column repeats
#: Table 2 (as the paper states it does) and the last cell is the 5 % column.
TABLE3_HEAVE_M = {
    0.00: {3.64: 0.768, 7.27: 0.113, 10.90: 0.008},
    0.03: {3.64: 0.592, 7.27: 0.132, 10.90: 0.025, 14.53: 0.008},
    0.04: {1.82: 0.213, 3.64: 0.422, 5.45: 0.533, 7.27: 0.048, 9.10: 0.058, 10.90: 0.017, 12.72: 0.015,
           14.53: 0.006, 16.35: 0.004, 18.20: 0.004},
    0.05: {0.40: 0.063, 1.59: 0.260, 1.82: 0.016, 1.89: 0.063, 2.18: 0.074, 3.08: 0.064, 3.64: 0.344,
           4.77: 0.084, 5.07: 0.237, 5.27: 0.659, 5.45: 0.143, 5.66: 0.106, 6.36: 0.041, 7.27: 0.033,
           7.66: 0.030, 8.95: 0.036, 9.10: 0.023, 10.54: 0.008, 10.90: 0.015, 12.53: 0.015, 12.72: 0.007,
           14.12: 0.011, 14.53: 0.003, 16.35: 0.002, 18.20: 0.003, 19.98: 0.002},
}
TABLE3_TORSION_RAD = {
    0.00: {3.64: 0.048, 7.27: 0.028, 10.90: 0.021, 14.53: 0.014, 18.20: 0.005},
    0.03: {3.64: 0.057, 7.27: 0.027, 10.90: 0.052, 14.53: 0.024, 18.20: 0.022},
    0.04: {1.82: 0.019, 3.64: 0.038, 5.45: 0.078, 7.27: 0.036, 9.10: 0.041, 10.90: 0.008, 12.72: 0.036,
           14.53: 0.007, 16.35: 0.020, 18.20: 0.003, 19.98: 0.003},
    0.05: {0.40: 0.009, 1.59: 0.013, 1.82: 0.002, 1.89: 0.003, 2.18: 0.003, 3.08: 0.003, 3.64: 0.034,
           4.77: 0.009, 5.07: 0.034, 5.27: 0.112, 5.45: 0.029, 5.66: 0.028, 6.36: 0.017, 7.27: 0.039,
           7.66: 0.021, 8.95: 0.021, 9.10: 0.008, 10.54: 0.016, 10.90: 0.022, 12.53: 0.028, 12.72: 0.008,
           14.12: 0.031, 14.53: 0.020, 16.35: 0.013, 18.20: 0.005, 19.98: 0.002},
}

#: Fig. 19 (5 % offset): slopes of the mean ln-divergence curves, 1/s.
LYAPUNOV_PITCH_PER_S = 1.78
LYAPUNOV_HEAVE_PER_S = 1.48

#: The text: "about 7 % of the chord" the system becomes unstable.
UNSTABLE_OFFSET = 0.07
