"""The numeric hot path, compiled with mypyc (``roadest_can/buildinfo.py``, ``setup.py``).

* :mod:`~roadest_can.kernels.lugre`: the one-wheel LuGre model, ``f`` with its Jacobians, written
  once for the plant, the estimators and the tests;
* :mod:`~roadest_can.kernels.propagate`: the substep propagation of state and covariance that the
  EKFs share;
* :mod:`~roadest_can.kernels.covariance`: the Joseph-form measurement update and the covariance
  checks;
* :mod:`~roadest_can.kernels.unpack`: the frame unpacker (signals out of a payload);
* :mod:`~roadest_can.kernels.candump`: the candump ``-L`` line parser.

Each is plain, fully typed Python; run interpreted it gives bit-identical results
(``tests/kernels/test_kernels.py`` checks them against numpy and cantools references,
``tests/bench/test_compiled.py`` the compiled build against the interpreted sources).
"""
