#!/bin/sh
# Runs the V4L2 and libcamera tests against the kernel's own test drivers (vivid, vimc) in a
# QEMU virtual machine: the host has no V4L2 device to test against, and loading drivers on a
# CI host is not allowed. The VM boots Debian's kernel with the host's / as its root file
# system (9p, read-only), so it runs the freshly built test binaries with nothing copied;
# results come back through a second, writable 9p share.
#
# Usage: run-capture-vm.sh BUILD_DIR        (ctest: capture/vm)
# PREPARE_ONLY=1: download, extract and build vimc.ko, then stop.
# Exit: 0 all guest tests passed, 1 a test failed, 77 this environment cannot run the VM
# (the message says why). Work files are cached in BUILD_DIR/capture-vm (about 400 MB).
set -eu
BUILD=$(cd "${1:?usage: run-capture-vm.sh BUILD_DIR}" && pwd)
HERE=$(cd "$(dirname "$0")" && pwd)
W=$BUILD/capture-vm
OUT=$W/out
T0=$(date +%s)
say() { echo "[vm-host +$(( $(date +%s) - T0 ))s] $*"; }
skip() { echo "SKIP: $*"; exit 77; }

for tool in qemu-system-x86_64 cpio gzip depmod modprobe make busybox; do
  command -v $tool >/dev/null 2>&1 || skip "$tool is missing (scripts/install-deps.sh installs it)"
done
# The kernel the headers on this machine are for (linux-headers-amd64 tracks Debian's kernel).
KVER=$(dpkg-query -W -f='${Depends}' linux-headers-amd64 2>/dev/null |
       sed -n 's/.*linux-headers-\([0-9][^ ,]*-amd64\).*/\1/p')
[ -n "$KVER" ] || skip "linux-headers-amd64 is not installed"
[ -d /usr/src/linux-headers-$KVER ] || skip "/usr/src/linux-headers-$KVER is missing"
SRC_TAR=$(ls /usr/src/linux-source-6.1.tar.xz 2>/dev/null || true)
[ -n "$SRC_TAR" ] || skip "linux-source-6.1 is not installed (vimc is built from it)"
mkdir -p $W/deb $OUT

# 1. Debian's kernel image (the package is downloaded, never installed), cached.
if [ ! -f $W/kroot/boot/vmlinuz-$KVER ]; then
  if [ ! -f $W/deb/linux-image-$KVER.deb ]; then
    (cd $W/deb && apt-get download -q linux-image-$KVER >/dev/null 2>&1) ||
      skip "cannot download linux-image-$KVER (no access to Debian's archive)"
    mv $W/deb/linux-image-${KVER}_*.deb $W/deb/linux-image-$KVER.deb
  fi
  rm -rf $W/kroot && mkdir -p $W/kroot
  M=./lib/modules/$KVER
  dpkg-deb --fsys-tarfile $W/deb/linux-image-$KVER.deb | tar -x -C $W/kroot \
    ./boot/vmlinuz-$KVER $M/modules.order $M/modules.builtin $M/modules.builtin.modinfo \
    $M/kernel/drivers/media $M/kernel/drivers/virtio $M/kernel/net/9p $M/kernel/fs/9p \
    $M/kernel/fs/netfs $M/kernel/fs/fscache
  rm -f $W/deb/linux-image-$KVER.deb
  say "kernel $KVER extracted"
fi

# 2. vimc.ko: Debian does not build it (CONFIG_VIDEO_VIMC unset); build it from the source.
if [ ! -f $W/vimc/vimc.ko ]; then
  rm -rf $W/vimc $W/src && mkdir -p $W/vimc $W/src
  xz -dc -T0 $SRC_TAR | tar -x -C $W/src --wildcards 'linux-source-6.1/drivers/media/test-drivers/vimc/*'
  cp $W/src/linux-source-6.1/drivers/media/test-drivers/vimc/* $W/vimc/
  rm -rf $W/src
  make -s -C /usr/src/linux-headers-$KVER M=$W/vimc CONFIG_VIDEO_VIMC=m modules > $W/vimc-build.log 2>&1 ||
    { cat $W/vimc-build.log; echo "FAIL: building vimc.ko"; exit 1; }
  say "vimc.ko built"
fi
mkdir -p $W/kroot/lib/modules/$KVER/updates
cp $W/vimc/vimc.ko $W/kroot/lib/modules/$KVER/updates/
depmod -b $W/kroot $KVER

for t in tests/capture/test_capture_vivid tests/capture/test_capture_vimc cli/artiface; do
  [ -x "$BUILD/$t" ] || skip "$BUILD/$t is not built"
done
[ "${PREPARE_ONLY:-0}" = 1 ] && { say "prepared (PREPARE_ONLY=1)"; exit 0; }

# 3. initramfs: busybox, the virtio and 9p modules, and an init that mounts the host's / and
# runs the guest script in it.
R=$(mktemp -d)
mkdir -p $R/bin $R/dev $R/proc $R/sys $R/newroot $R/mods
cp "$(command -v busybox)" $R/bin/busybox
for a in sh mount insmod sed cat mkdir chroot poweroff sync; do ln -s busybox $R/bin/$a; done
i=10
for m in virtio_pci 9pnet_virtio 9p; do modprobe -d $W/kroot -S $KVER --show-depends $m; done |
  awk '$1 == "insmod" && !seen[$2]++ {print $2}' | while read -r f; do
    cp "$f" $R/mods/$i-$(basename "$f"); i=$((i + 1)); done
cat > $R/init <<'INIT'
#!/bin/sh
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in /mods/*.ko; do insmod $m; done
arg() { sed -n "s/.*$1=\([^ ]*\).*/\1/p" /proc/cmdline; }
S=$(arg artiface.script); B=$(arg artiface.build); O=$(arg artiface.out)
mount -t 9p -o trans=virtio,version=9p2000.L,ro,cache=loose,msize=524288 hostroot /newroot
mount -t proc proc /newroot/proc; mount -t sysfs sys /newroot/sys; mount -t devtmpfs dev /newroot/dev
mount -t tmpfs tmp /newroot/tmp; mount -t tmpfs run /newroot/run
# Host folders under /tmp (a clone or build tree there) are hidden by the tmpfs: each comes
# as its own read-only share, mounted back at its place.
for s in $(arg artiface.tmpshares | sed 's/,/ /g'); do
  mkdir -p /newroot${s#*:}
  mount -t 9p -o trans=virtio,version=9p2000.L,ro,cache=loose,msize=524288 ${s%%:*} /newroot${s#*:}
done
mount -t 9p -o trans=virtio,version=9p2000.L,msize=524288 out /newroot$O
chroot /newroot /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/tmp \
  BUILD=$B OUT=$O KROOT=$(arg artiface.kroot) /bin/sh $S
sync; poweroff -f
INIT
chmod +x $R/init
(cd $R && find . | cpio -o -H newc --quiet | gzip -1) > $W/initrd.gz
rm -rf $R
say "initramfs built"

# 4. Boot (software emulation: KVM is not usable on these hosts). QEMU's exit code says
# nothing about the tests: the guest writes its verdict to $OUT/result.
rm -f $OUT/result $OUT/*.afv $OUT/*.csv
# The guest mounts a tmpfs over /tmp; the folders of /tmp this run needs are shared apart.
TMPSHARES="" TMPDEVS=""
n=0
for d in "$HERE" "$BUILD"; do
  case "$d" in
    /tmp/?*)
      top=/tmp/$(printf '%s' "${d#/tmp/}" | cut -d/ -f1)
      case ",$TMPSHARES," in *":$top,"*) continue ;; esac
      TMPSHARES="${TMPSHARES:+$TMPSHARES,}tmp$n:$top"
      TMPDEVS="$TMPDEVS -virtfs local,path=$top,mount_tag=tmp$n,security_model=none,readonly=on,multidevs=remap"
      n=$((n + 1)) ;;
  esac
done
timeout ${VM_TIMEOUT:-900} qemu-system-x86_64 -accel tcg -cpu max -m 2048 -smp 2 -nographic \
  -no-reboot -nic none -kernel $W/kroot/boot/vmlinuz-$KVER -initrd $W/initrd.gz \
  -append "console=ttyS0 quiet loglevel=3 panic=-1 artiface.script=$HERE/guest-tests.sh artiface.build=$BUILD artiface.out=$OUT artiface.kroot=$W/kroot artiface.tmpshares=$TMPSHARES" \
  -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap $TMPDEVS \
  -virtfs local,path=$OUT,mount_tag=out,security_model=none,multidevs=remap \
  > $OUT/console.log 2>&1 || true
grep -E '^\[guest|^\[ +(OK|FAILED|SKIPPED|PASSED) |^\[==========\]|^vivid |^FAIL|^recording|frames read|^  ' $OUT/console.log | tr -d '\r' || true
RESULT=$(cat $OUT/result 2>/dev/null || echo missing)
say "VM finished, guest result: $RESULT (console: $OUT/console.log)"
[ "$RESULT" = 0 ]
