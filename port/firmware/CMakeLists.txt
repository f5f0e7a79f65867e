# Firmware images. Each runs a fixed check, prints through semihosting and exits;
# tests/firmware/ runs them in QEMU from the host build.

# The port itself: start-up, static constructors, FPU, console formatting.
contour_add_firmware(port_smoke SOURCES port_smoke/main.cpp)

# Forward kinematics and Jacobian of the default robot in float, compared on the host.
contour_add_firmware(fk_check SOURCES fk_check/main.cpp)
