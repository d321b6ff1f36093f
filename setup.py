"""The one compiled part: the planar snake's substep loop (sim/planar/_substeps.c, issue 15).

Everything else is in pyproject.toml. The extension is optional: where no C compiler is found
the install goes on without it, and sim.planar.substeps runs the same loop in numpy (the same
results, bit for bit, about four times slower; tests/test_planar_substeps.py checks both).
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "sim.planar._substeps", ["sim/planar/_substeps.c"], optional=True,
    # numpy rounds a * b + c twice; a fused multiply-add would round once and change the bits
    extra_compile_args=["-O2", "-ffp-contract=off"],
    py_limited_api=False,
)])
