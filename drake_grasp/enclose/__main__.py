"""``python -m drake_grasp.enclose``: print the measured convergence rates and planning times."""

from drake_grasp.enclose.knots import convergence_report, time_plan

for name, rate in convergence_report().items():
    print(f"{name}: order {rate.order:.3f}, error ratio {rate.ratio:.4g}")
for key, value in time_plan().items():
    print(f"{key}: {value * 1e3:.3f} ms" if key.endswith("_s") else f"{key}: {value:.1f}")
