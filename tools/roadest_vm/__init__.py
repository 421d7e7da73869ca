"""A small qemu virtual machine with a real SocketCAN stack (vcan0, vcan1) for the vcan tests.

The kernel of our machines and CI has no SocketCAN, so the tests that need a real kernel CAN stack
boot a stock Debian kernel under qemu. The guest shares the host's root filesystem read-only (9p,
with a tmpfs overlay on top), loads the CAN modules, brings up ``vcan0`` and ``vcan1`` (CAN FD
capable, MTU 72) and runs one command in the host's own tree; its output comes back on the serial
console and its exit status through a writable 9p share.

Layers, one module each:

* :mod:`.cache`     where downloads and built images are kept, and a lock around building them;
* :mod:`.kernel`    resolve, download and unpack the Debian kernel, and its module dependencies;
* :mod:`.initramfs` the ``newc`` cpio archive with busybox, the modules and the guest init;
* :mod:`.guest`     the guest's PID 1 (a POSIX sh script) and the per-run command script;
* :mod:`.qemu`      accelerator choice and the qemu command line;
* :mod:`.runner`    prepare the image and run one command: :func:`run_in_vm`;
* :mod:`.vcan`      is a native ``vcan0`` usable here (then no VM is needed);
* :mod:`.junit`     read the inner pytest's JUnit XML back into per-test outcomes;
* :mod:`.pytest_plugin` the pytest hooks that route ``vcan`` tests natively or into the VM.
"""

from roadest_vm.runner import VmImage, VmRun, build_image, run_in_vm
from roadest_vm.vcan import native_vcan_problem

__all__ = ["VmImage", "VmRun", "build_image", "native_vcan_problem", "run_in_vm"]
