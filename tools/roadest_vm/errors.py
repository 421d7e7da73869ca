"""The VM harness's one exception (it is tooling: the product's exception tree does not know it)."""


class VmError(Exception):
    """The test virtual machine could not be prepared or booted."""
