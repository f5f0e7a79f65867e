# The samples of a run-time contour the pil_load image learns: the firmware build's
# default for CONTOUR_PIL_LOAD_CAPACITY (port/firmware/CMakeLists.txt), and the capacity
# the host's test of the image expects it to name when it refuses a longer file
# (tests/firmware/CMakeLists.txt). Its task reference keeps the codes of that many
# samples of a constant orientation (9 bytes each), of which contour_pil_load_turning_default
# may turn (6 bytes more each): the pool is 9 capacity + 6 turning bytes, and a contour
# that turns throughout fits to (9 capacity + 6 turning) / 15 samples. `./run audit` reports the
# longest contour that fits the Cortex-M4F's RAM beside the image's fixed RAM and stack,
# of a constant orientation (max_runtime_samples) and turning (max_runtime_samples_turning);
# the capacity is the first, rounded down to whole blocks of 16.
set(contour_pil_load_capacity_default 2688)
set(contour_pil_load_turning_default 0)
