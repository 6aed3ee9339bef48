#!/bin/sh
# Runs INSIDE the QEMU guest of run-capture-vm.sh: root is the host's / (read-only), $OUT is
# writable. Loads vivid and vimc, then runs the V4L2 tests on vivid, the libcamera tests on
# vimc, and `artiface record` of a take through libcamera. Writes the verdict to $OUT/result.
OUT=${OUT:?}; BUILD=${BUILD:?}; KROOT=${KROOT:?}
rc=0
t() { echo "[guest $(cut -d' ' -f1 /proc/uptime)s] $*"; }
step() { name=$1; shift; t "BEGIN $name"; "$@"; r=$?; t "END $name rc=$r"; [ $r -eq 0 ] || rc=1; }
echo 1 > $OUT/result
step load-vivid modprobe -d $KROOT vivid n_devs=1
step load-vimc modprobe -d $KROOT vimc
# No udev daemon in the guest; libcamera lists only devices udev has "initialized".
mkdir -p /run/udev/data
for d in /sys/bus/media/devices/* /sys/class/video4linux/*; do
  [ -r "$d/dev" ] && read -r mm < "$d/dev" && echo "I:1000000" > /run/udev/data/c$mm
done
VIVID=""
for n in /sys/class/video4linux/video*; do
  [ "$(cat $n/name)" = "vivid-000-vid-cap" ] && VIVID=/dev/$(basename $n)
done
t "vivid capture node: ${VIVID:-none}"
# The vivid test pattern without its on-screen text, so that every pixel is known.
[ -n "$VIVID" ] && v4l2-ctl -d $VIVID -c osd_text_mode=2
export ARTIFACE_VIVID_DEVICE=$VIVID ARTIFACE_TEST_OUT=$OUT LIBCAMERA_LOG_LEVELS=*:ERROR
step vivid $BUILD/tests/capture/test_capture_vivid
step vimc $BUILD/tests/capture/test_capture_vimc
step devices $BUILD/cli/artiface devices
CAM=$($BUILD/cli/artiface devices --specs | grep '^libcamera:' | head -1)
t "libcamera camera: ${CAM:-none}"
step record-vimc $BUILD/cli/artiface record --source "$CAM" --width 640 --height 480 --frames 30 --codec raw --out $OUT/vimc-take.afv
step info-vimc $BUILD/cli/artiface capture info $OUT/vimc-take.afv
echo $rc > $OUT/result
