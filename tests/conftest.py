"""Root conftest of the test suite.

The ``vcan``-marked tests need a real SocketCAN ``vcan0``: the plugin runs them natively when this
machine has one, otherwise inside the project's qemu VM, reporting each as passed or failed
(see :mod:`roadest_can.vm.pytest_plugin`; ``ROADEST_VCAN=auto|native|vm`` forces a route).
"""

pytest_plugins = ["roadest_can.vm.pytest_plugin"]
