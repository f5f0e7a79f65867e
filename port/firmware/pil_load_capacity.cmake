# The samples of a run-time contour the pil_load image learns: the firmware build's
# default for CONTOUR_PIL_LOAD_CAPACITY (port/firmware/CMakeLists.txt), and the capacity
# the host's test of the image expects it to name when it refuses a longer file
# (tests/firmware/CMakeLists.txt). `./run audit` reports the longest contour that fits
# the Cortex-M4F's RAM beside the image's fixed RAM and stack (max_runtime_samples);
# this is that, rounded down to whole blocks of 16.
set(contour_pil_load_capacity_default 2144)
