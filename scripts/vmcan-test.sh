#!/usr/bin/env bash
# vmcan-test.sh - prove the SocketCAN backend on a real Linux CAN stack: boot a throw-away QEMU VM
# from Debian's stock kernel, load can/can-raw/can-dev/vcan, create vcan0, and run the servo
# plant (hilbench-dut example `vmcan_plant`: run_trial + SocketCanDut, paced to the wall clock)
# on one side of vcan0 and the 003 reference PI (`vmcan_controller`:
# run_controller_on_socketcan) on the other, as two processes. Then the same pair in lockstep
# (HarnessSync/DutSyncAck over vcan0, virtual time): the plant's trace must equal its in-process
# trial's bit for bit.
#
# Usage: scripts/vmcan-test.sh            (from anywhere; needs root for apt-get on first run)
# Exit:  0 both sides passed, 1 a side failed, 2 the VM gave no result / set-up failed.
# Env:   VMCAN_DIR (cache; default target/vmcan), VM_TIMEOUT (s, 180), VM_MEM (512M),
#        VM_SMP (1), ACCEL (tcg | kvm), TRIAL_S (3: plant-side trial length, s),
#        CARGO_TARGET_DIR (as cargo's).
#
# Why a VM: the CI machine's kernel has no CAN support (opening a CAN socket fails with errno
# 97). The VM boots the uncompressed vmlinux of Debian's linux-image-amd64 (not -cloud-amd64,
# which has no CAN modules) with a busybox initramfs; the test programs are built statically
# (crt-static on the host target), so the initramfs needs no libc. Everything downloaded is
# cached under $VMCAN_DIR: the second run only rebuilds what changed and boots.
set -euo pipefail

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
WORK=${VMCAN_DIR:-$REPO/target/vmcan}
VM_TIMEOUT=${VM_TIMEOUT:-180}
VM_MEM=${VM_MEM:-512M}
VM_SMP=${VM_SMP:-1}
ACCEL=${ACCEL:-tcg}
TRIAL_S=${TRIAL_S:-3}
CAN_MODULES="can can-raw can-dev vcan"
t0=$EPOCHREALTIME
log() { awk -v s="$t0" -v e="$EPOCHREALTIME" -v m="$*" 'BEGIN { printf "[vmcan %6.2fs] %s\n", e - s, m }'; }
mkdir -p "$WORK/debs"

# ------------------------------------------------------------------ 1. packages (Debian only)
need=()
for p in qemu-system-x86 busybox-static kmod xz-utils binutils; do
  dpkg -s "$p" >/dev/null 2>&1 || need+=("$p")
done
kpkg() { apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-[0-9]/ { print $2; exit }'; }
KPKG=$(kpkg || true)
if [ ${#need[@]} -gt 0 ] || [ -z "$KPKG" ]; then
  log "apt-get update"
  apt-get update -qq
  KPKG=$(kpkg)
fi
if [ ${#need[@]} -gt 0 ]; then
  log "installing ${need[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
[ -n "$KPKG" ] || { echo "vmcan: cannot resolve linux-image-amd64 with apt-cache" >&2; exit 2; }
KVER=${KPKG#linux-image-}

# ------------------------------------------------------------------ 2. kernel (downloaded, not installed)
if [ ! -f "$WORK/vmlinux-$KVER" ]; then
  log "downloading $KPKG"
  (cd "$WORK/debs" && chown _apt: . 2>/dev/null || true; apt-get download -qq "$KPKG")
  rm -rf "$WORK/kernel" && mkdir "$WORK/kernel"
  dpkg-deb -x "$WORK/debs/${KPKG}"_*.deb "$WORK/kernel"
  # QEMU boots the uncompressed ELF vmlinux directly (PVH); saves ~3 s of XZ under TCG.
  VZ=$WORK/kernel/boot/vmlinuz-$KVER
  off=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$VZ" | head -1 | cut -d: -f1)
  tail -c +$((off + 1)) "$VZ" | xz -dc --single-stream > "$WORK/vmlinux.tmp" 2>/dev/null || true
  [ "$(head -c 4 "$WORK/vmlinux.tmp" | tail -c 3)" = ELF ] || { echo "vmcan: vmlinux extraction failed" >&2; exit 2; }
  mv "$WORK/vmlinux.tmp" "$WORK/vmlinux-$KVER"
fi
MODDIR=$WORK/kernel/lib/modules/$KVER

# ------------------------------------------------------------------ 3. static test programs
HOST=$(rustc -vV | sed -n 's/^host: //p')
TARGET_DIR=${CARGO_TARGET_DIR:-$REPO/target}
log "building vmcan_plant and vmcan_controller (static, $HOST)"
# --target keeps these static builds apart from the normal host builds (RUSTFLAGS then applies
# to the target crates only, not to build scripts and proc macros).
(cd "$REPO" && RUSTFLAGS='-C target-feature=+crt-static' cargo build -q --release \
  -p hilbench-dut --features socketcan --examples --target "$HOST")
BIN=$TARGET_DIR/$HOST/release/examples
for b in vmcan_plant vmcan_controller; do
  if readelf -lW "$BIN/$b" | grep -q 'program interpreter'; then
    echo "vmcan: $BIN/$b is not statically linked" >&2; exit 2
  fi
done

# ------------------------------------------------------------------ 4. initramfs
RUN=$(mktemp -d "$WORK/run.XXXXXX")
trap 'rm -rf "$RUN"' EXIT
ROOT=$RUN/rootfs
mkdir -p "$ROOT"/{bin,proc,sys,dev,tmp,lib/modules}
cp /bin/busybox "$ROOT/bin/"
for a in sh mount insmod ip poweroff echo cat sleep; do ln -s busybox "$ROOT/bin/$a"; done
declare -A seen=(); order=()
add_mod() {                       # a module and its dependencies, dependencies first
  local name=${1//_/-} f deps d
  [ -n "${seen[$name]:-}" ] && return; seen[$name]=1
  f=$(find "$MODDIR" \( -name "$name.ko*" -o -name "${name//-/_}.ko*" \) | head -1)
  [ -n "$f" ] || { echo "vmcan: module $name not in $KPKG" >&2; exit 2; }
  # The .deb ships no modules.dep: resolve from the module itself.
  deps=$(modinfo -F depends "$f")
  for d in ${deps//,/ }; do add_mod "$d"; done
  cp "$f" "$ROOT/lib/modules/"; order+=("$(basename "$f")")
}
for m in $CAN_MODULES; do add_mod "$m"; done
objcopy --strip-debug "$BIN/vmcan_plant" "$ROOT/plant"
objcopy --strip-debug "$BIN/vmcan_controller" "$ROOT/controller"
CTRL_S=$(awk -v t="$TRIAL_S" "BEGIN { print t + 1.5 }")   # outlives the plant's virtual-time run and trial
cat > "$ROOT/init" <<EOF
#!/bin/sh
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sysfs /sys; mount -t devtmpfs devtmpfs /dev
for m in ${order[*]}; do insmod /lib/modules/\$m || echo "insmod \$m failed"; done
ip link add dev vcan0 type vcan && ip link set vcan0 up || echo "vcan0 set-up failed"
/controller vcan0 $CTRL_S 2 0.5 &
cpid=\$!
/plant vcan0 $TRIAL_S
prc=\$?
wait \$cpid
crc=\$?
# Lockstep: the controller listens first; the plant's trial must match its in-process one.
/controller vcan0 lockstep 2 0.5 &
lpid=\$!
sleep 1
/plant vcan0 $TRIAL_S lockstep
lprc=\$?
wait \$lpid
lcrc=\$?
echo "VMCAN_RC=plant:\$prc,controller:\$crc,lockstep_plant:\$lprc,lockstep_controller:\$lcrc"
poweroff -f
EOF
chmod +x "$ROOT/init"
(cd "$ROOT" && find . | busybox cpio -o -H newc 2>/dev/null | gzip -1) > "$RUN/initrd.gz"

# ------------------------------------------------------------------ 5. boot
ACCEL_ARGS=(-accel tcg)
[ "$ACCEL" = kvm ] && ACCEL_ARGS=(-accel kvm -cpu host)
log "booting $KPKG (accel=$ACCEL, smp=$VM_SMP)"
b0=$EPOCHREALTIME
set +e
timeout "$VM_TIMEOUT" qemu-system-x86_64 "${ACCEL_ARGS[@]}" -m "$VM_MEM" -smp "$VM_SMP" \
  -nodefaults -display none -serial stdio -no-reboot \
  -kernel "$WORK/vmlinux-$KVER" -initrd "$RUN/initrd.gz" \
  -append "console=ttyS0 panic=-1 quiet mitigations=off" </dev/null > "$RUN/vm.log" 2>&1
qrc=$?
set -e
tr -d '\r' < "$RUN/vm.log" | grep -v '^$' || true
awk -v s="$b0" -v e="$EPOCHREALTIME" -v q="$qrc" 'BEGIN { printf "vm wall time: %.2fs (qemu rc=%s)\n", e - s, q }'
res=$(tr -d '\r' < "$RUN/vm.log" | sed -n 's/^VMCAN_RC=//p' | tail -1)
log "done"
if [ -z "$res" ]; then echo "RESULT: FAIL (no result from the VM: timeout or crash, qemu rc=$qrc)"; exit 2; fi
if [ "$res" = "plant:0,controller:0,lockstep_plant:0,lockstep_controller:0" ]; then echo "RESULT: PASS ($res)"; exit 0; fi
echo "RESULT: FAIL ($res)"
exit 1
