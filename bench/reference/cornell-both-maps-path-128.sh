#!/bin/sh
# Made bench/reference/cornell-both-maps-path-128.exr, the converged image of
# the glass + mirror sphere box for bench/mitsuba_equal_time.py (not used by
# CI): Mitsuba 3.9.1 llvm_ad_rgb `path` (max_depth -1) at 8192 spp, 128x128
# (about 200 CPU-seconds; 29 minutes on the loaded shared machine).
set -e
python3 bench/mitsuba_reference.py scenes/cornell-both-maps.xml \
    bench/reference/cornell-both-maps-path-128.exr 8192 -D res=128
