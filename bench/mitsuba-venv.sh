# Sourced by the Mitsuba benchmarks: Mitsuba 3.9.1 and Dr.Jit 1.5.0 from PyPI in
# build/mitsuba-venv (the versions measured in docs/PERFORMANCE.md). Sets MITSUBA_PYTHON.
if [ ! -x build/mitsuba-venv/bin/python ]; then
  python3 -m venv build/mitsuba-venv
  build/mitsuba-venv/bin/pip install -q mitsuba==3.9.1 drjit==1.5.0 numpy
fi
MITSUBA_PYTHON=build/mitsuba-venv/bin/python
