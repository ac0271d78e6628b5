//! The simulated MCU: a safe wrapper over the few functions of `dut-adapters/c/avr_shim.c`,
//! which drives libsimavr (Debian's `libsimavr-dev`, linked `-lsimavr -lelf` by build.rs).
//!
//! Why a C shim rather than the `simavr-ffi` crate or bindings to `avr_t`: simavr's `avr_t` is
//! a large struct whose layout follows the build options of the installed library, so reading
//! its `cycle`, `pc`, `state` and `sreg` from Rust would mean mirroring it by hand; the shim
//! reads them in C against the installed headers. `simavr-ffi` vendors and builds its own
//! simavr with bindgen (a libclang dependency) where the system one is already packaged.

// The foreign calls need unsafe; this module is the only place in the adapter that has it.
#![allow(unsafe_code)]

use super::mcp2515::Mcp2515;
use super::{cycles_ceil, time_of_cycle};
use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;

#[repr(C)]
#[derive(Copy, Clone, Debug, Default)]
struct RawEdge {
    cycle: u64,
    level: u32,
}

#[repr(C)]
struct HbAvr {
    _private: [u8; 0],
}

/// `hb_spi_reply` of the shim.
#[repr(C)]
struct SpiReply {
    miso: u32,
    int_low: u32,
    wake_cycle: u64,
}

type SpiCallback =
    extern "C" fn(ctx: *mut c_void, kind: u32, value: u32, cycle: u64, out: *mut SpiReply);

extern "C" {
    #[allow(clippy::too_many_arguments)]
    fn hb_avr_new(
        elf: *const c_char,
        mcu: *const c_char,
        freq_hz: u32,
        port: c_char,
        pin: c_int,
        uart: c_char,
        vcc_mv: u32,
        err: *mut c_char,
        err_len: usize,
    ) -> *mut HbAvr;
    fn hb_avr_free(h: *mut HbAvr);
    fn hb_avr_has_adc(h: *const HbAvr, channel: c_int) -> c_int;
    fn hb_avr_set_adc_mv(h: *mut HbAvr, channel: c_int, mv: u32);
    fn hb_avr_run_until(h: *mut HbAvr, target: u64) -> c_int;
    fn hb_avr_cycle(h: *const HbAvr) -> u64;
    fn hb_avr_pc(h: *const HbAvr) -> u32;
    fn hb_avr_interrupts_on(h: *const HbAvr) -> c_int;
    fn hb_avr_take_edges(h: *mut HbAvr, out: *mut RawEdge, max: u32, lost: *mut u32) -> u32;
    fn hb_avr_take_uart(h: *mut HbAvr, out: *mut u8, max: u32, lost: *mut u32) -> u32;
    fn hb_avr_take_log(h: *mut HbAvr, out: *mut c_char, max: u32) -> u32;
    #[allow(clippy::too_many_arguments)]
    fn hb_avr_attach_spi(
        h: *mut HbAvr,
        cs_port: c_char,
        cs_pin: c_int,
        int_port: c_char,
        int_pin: c_int,
        cb: SpiCallback,
        ctx: *mut c_void,
        err: *mut c_char,
        err_len: usize,
    ) -> c_int;
    fn hb_avr_spi_update(h: *mut HbAvr, int_low: c_int, wake_cycle: u64);
    fn hb_avr_watch_pin(
        h: *mut HbAvr,
        port: c_char,
        pin: c_int,
        id: u32,
        err: *mut c_char,
        err_len: usize,
    ) -> c_int;
    fn hb_avr_set_pin(h: *mut HbAvr, port: c_char, pin: c_int, level: c_int) -> c_int;
}

/// The MCP2515 on the MCU's SPI bus, as the shim's callback reaches it.
#[derive(Debug)]
struct Bridge {
    chip: Mcp2515,
    f_cpu_hz: u32,
    /// The model panicked inside a callback (a bug of the model, never the firmware's): the
    /// adapter ends the trial rather than unwinding into C.
    poisoned: bool,
}

impl Bridge {
    fn reply(&self, miso: u8) -> SpiReply {
        SpiReply {
            miso: u32::from(miso),
            int_low: u32::from(self.chip.int_low()),
            wake_cycle: self
                .chip
                .next_event()
                .map_or(0, |t| cycles_ceil(t, self.f_cpu_hz).max(1)),
        }
    }
}

/// The shim's SPI callback: an SPI byte (kind 0), a CS edge (1) or a wake-up (2) at `cycle`.
extern "C" fn spi_callback(
    ctx: *mut c_void,
    kind: u32,
    value: u32,
    cycle: u64,
    out: *mut SpiReply,
) {
    // SAFETY: `ctx` is the `Bridge` that `Sim::attach_mcp2515` leaked into a raw pointer and
    // only `Drop` frees; the shim calls back only from inside `hb_avr_run_until`, while `Sim`
    // holds no other reference to it. `out` points to the shim's reply on its stack.
    let bridge = unsafe { &mut *ctx.cast::<Bridge>() };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let t = time_of_cycle(cycle, bridge.f_cpu_hz);
        let miso = match kind {
            0 => bridge.chip.transfer(value as u8, t),
            1 => {
                bridge.chip.chip_select(value == 0, t);
                0xFF
            }
            _ => {
                bridge.chip.advance(t);
                0xFF
            }
        };
        bridge.reply(miso)
    }));
    let reply = result.unwrap_or_else(|_| {
        bridge.poisoned = true;
        SpiReply {
            miso: 0xFF,
            int_low: 0,
            wake_cycle: 0,
        }
    });
    // SAFETY: see above.
    unsafe { out.write(reply) };
}

/// How a run of the MCU ended.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Stop {
    /// It reached the cycle asked for.
    Reached,
    /// simavr stopped it: the program ended or looped forever with interrupts off.
    Done,
    /// simavr declared it crashed (a bad jump or opcode).
    Crashed,
    /// It went to sleep with interrupts off: nothing can wake it.
    SleepNoWake,
    /// It was reset (watchdog, or a reset instruction of the MCU).
    Reset,
    /// The PC left the program's code (a bad jump or return address).
    BadPc,
    /// It jumps to itself with interrupts off: it can never do anything again.
    Hang,
    /// It jumped to the reset vector without a reset (a null function pointer).
    NullJump,
}

/// A pin edge.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct Edge {
    /// The CPU cycle at which the pin changed.
    pub cycle: u64,
    /// Its new level.
    pub high: bool,
    /// Which pin: 0 the pulse pin, else the id [`Sim::watch_pin`] gave it.
    pub pin: u32,
}

/// One simulated MCU with firmware loaded.
#[derive(Debug)]
pub struct Sim {
    raw: *mut HbAvr,
    raw_edges: Vec<RawEdge>,
    /// The MCP2515, owned through this pointer (from `Box::into_raw`, freed in `Drop`).
    bridge: *mut Bridge,
}

// The simavr instance is owned by this value alone and touched only through `&mut self`;
// simavr keeps no thread-local state. (The shim's logger hook routes by instance.)
unsafe impl Send for Sim {}

const EDGES_PER_TAKE: u32 = 8192;

impl Sim {
    /// Loads `elf` onto a fresh `mcu` at `f_cpu_hz`, recording the edges of pin `pulse`
    /// (port, bit; `None`: no pulse pin) and capturing UART `uart`.
    pub fn new(
        elf: &Path,
        mcu: &str,
        f_cpu_hz: u32,
        pulse: Option<(char, u8)>,
        uart: u8,
        vcc_mv: u32,
    ) -> Result<Sim, String> {
        let (port, bit) = pulse.unwrap_or(('\0', 0));
        let path = CString::new(elf.as_os_str().as_encoded_bytes())
            .map_err(|_| "the path has a NUL byte".to_string())?;
        let mcu = CString::new(mcu).map_err(|_| "the MCU name has a NUL byte".to_string())?;
        let mut err = vec![0u8; 256];
        // SAFETY: both strings are NUL-terminated and outlive the call; `err` is writable for
        // its length, which is passed. Port and UART are ASCII.
        let raw = unsafe {
            hb_avr_new(
                path.as_ptr(),
                mcu.as_ptr(),
                f_cpu_hz,
                port as u8 as c_char,
                c_int::from(bit),
                (b'0' + uart) as c_char,
                vcc_mv,
                err.as_mut_ptr().cast(),
                err.len(),
            )
        };
        if raw.is_null() {
            let end = err.iter().position(|b| *b == 0).unwrap_or(err.len());
            return Err(String::from_utf8_lossy(&err[..end]).into_owned());
        }
        Ok(Sim {
            raw,
            raw_edges: vec![RawEdge::default(); EDGES_PER_TAKE as usize],
            bridge: std::ptr::null_mut(),
        })
    }

    /// Puts `chip` on the MCU's SPI bus, selected by pin `cs` and driving pin `int` (port, bit).
    pub fn attach_mcp2515(
        &mut self,
        chip: Mcp2515,
        f_cpu_hz: u32,
        cs: (char, u8),
        int: (char, u8),
    ) -> Result<(), String> {
        if !self.bridge.is_null() {
            return Err("an MCP2515 is attached already".into());
        }
        let bridge = Box::into_raw(Box::new(Bridge {
            chip,
            f_cpu_hz,
            poisoned: false,
        }));
        let mut err = vec![0u8; 256];
        // SAFETY: `raw` is live; `bridge` stays valid until Drop, which frees the simavr
        // instance (and so its callbacks) first; `err` is writable for its length.
        let rc = unsafe {
            hb_avr_attach_spi(
                self.raw,
                cs.0 as u8 as c_char,
                c_int::from(cs.1),
                int.0 as u8 as c_char,
                c_int::from(int.1),
                spi_callback,
                bridge.cast(),
                err.as_mut_ptr().cast(),
                err.len(),
            )
        };
        if rc != 0 {
            // SAFETY: the shim kept no pointer to it on failure.
            drop(unsafe { Box::from_raw(bridge) });
            let end = err.iter().position(|b| *b == 0).unwrap_or(err.len());
            return Err(String::from_utf8_lossy(&err[..end]).into_owned());
        }
        self.bridge = bridge;
        Ok(())
    }

    /// The MCP2515, between runs.
    pub fn mcp2515(&mut self) -> Option<&mut Mcp2515> {
        // SAFETY: between runs nothing else references the bridge; `&mut self` guarantees
        // this borrow is the only one.
        unsafe { self.bridge.as_mut().map(|b| &mut b.chip) }
    }

    /// The MCP2515, read only.
    pub fn mcp2515_ref(&self) -> Option<&Mcp2515> {
        // SAFETY: as above; `&self` forbids a concurrent `&mut` through this `Sim`.
        unsafe { self.bridge.as_ref().map(|b| &b.chip) }
    }

    /// Whether the MCP2515 model failed inside a callback.
    pub fn mcp2515_poisoned(&self) -> bool {
        // SAFETY: as above, read only.
        unsafe { self.bridge.as_ref().is_some_and(|b| b.poisoned) }
    }

    /// After changing the MCP2515 between runs: its INT pin and wake-up to the MCU.
    pub fn sync_mcp2515(&mut self) {
        // SAFETY: as above.
        let Some(b) = (unsafe { self.bridge.as_ref() }) else {
            return;
        };
        let r = b.reply(0xFF);
        // SAFETY: `raw` is live.
        unsafe { hb_avr_spi_update(self.raw, r.int_low as c_int, r.wake_cycle) }
    }

    /// Records the edges of `pin` (port, bit) among [`Sim::take_edges`]'s, as pin `id` (1..).
    pub fn watch_pin(&mut self, pin: (char, u8), id: u32) -> Result<(), String> {
        let mut err = vec![0u8; 256];
        // SAFETY: `raw` is live; `err` is writable for its length, which is passed.
        let rc = unsafe {
            hb_avr_watch_pin(
                self.raw,
                pin.0 as u8 as c_char,
                c_int::from(pin.1),
                id,
                err.as_mut_ptr().cast(),
                err.len(),
            )
        };
        if rc != 0 {
            let end = err.iter().position(|b| *b == 0).unwrap_or(err.len());
            return Err(String::from_utf8_lossy(&err[..end]).into_owned());
        }
        Ok(())
    }

    /// Drives input `pin` (port, bit) to `high` from outside; false when simavr lacks the port.
    pub fn set_pin(&mut self, pin: (char, u8), high: bool) -> bool {
        // SAFETY: `raw` is live.
        unsafe {
            hb_avr_set_pin(
                self.raw,
                pin.0 as u8 as c_char,
                c_int::from(pin.1),
                c_int::from(high),
            ) == 0
        }
    }

    /// Whether the MCU has ADC input `channel`.
    pub fn has_adc(&self, channel: u8) -> bool {
        // SAFETY: `raw` is a live instance (freed only in Drop).
        unsafe { hb_avr_has_adc(self.raw, c_int::from(channel)) != 0 }
    }

    /// Sets ADC input `channel` to `mv` millivolts.
    pub fn set_adc_mv(&mut self, channel: u8, mv: u32) {
        // SAFETY: as above; the shim ignores a channel the MCU lacks.
        unsafe { hb_avr_set_adc_mv(self.raw, c_int::from(channel), mv) }
    }

    /// Runs until the cycle count reaches `target`, or the MCU stops.
    pub fn run_until(&mut self, target: u64) -> Stop {
        // SAFETY: as above.
        match unsafe { hb_avr_run_until(self.raw, target) } {
            0 => Stop::Reached,
            2 => Stop::Crashed,
            3 => Stop::SleepNoWake,
            4 => Stop::Reset,
            5 => Stop::BadPc,
            6 => Stop::Hang,
            7 => Stop::NullJump,
            _ => Stop::Done,
        }
    }

    /// The cycle count.
    pub fn cycle(&self) -> u64 {
        // SAFETY: as above.
        unsafe { hb_avr_cycle(self.raw) }
    }

    /// The program counter, in bytes (as simavr and avr-objdump count).
    pub fn pc(&self) -> u32 {
        // SAFETY: as above.
        unsafe { hb_avr_pc(self.raw) }
    }

    /// Whether interrupts are enabled (SREG I).
    pub fn interrupts_on(&self) -> bool {
        // SAFETY: as above.
        unsafe { hb_avr_interrupts_on(self.raw) != 0 }
    }

    /// Appends the edges recorded since the last call to `out`; returns how many edges were
    /// lost because the pin toggled faster than the buffer holds.
    pub fn take_edges(&mut self, out: &mut Vec<Edge>) -> u64 {
        let mut lost_total = 0u64;
        loop {
            let mut lost = 0u32;
            // SAFETY: `raw_edges` holds EDGES_PER_TAKE elements, as passed.
            let n = unsafe {
                hb_avr_take_edges(
                    self.raw,
                    self.raw_edges.as_mut_ptr(),
                    EDGES_PER_TAKE,
                    &mut lost,
                )
            };
            lost_total += u64::from(lost);
            out.extend(self.raw_edges[..n as usize].iter().map(|e| Edge {
                cycle: e.cycle,
                high: e.level & 1 != 0,
                pin: e.level >> 1,
            }));
            if n < EDGES_PER_TAKE {
                return lost_total;
            }
        }
    }

    /// Appends the UART bytes sent since the last call to `out`; returns how many were lost.
    pub fn take_uart(&mut self, out: &mut Vec<u8>) -> u64 {
        let mut buf = [0u8; 4096];
        let mut lost = 0u32;
        // SAFETY: `buf` is writable for its length, as passed.
        let n =
            unsafe { hb_avr_take_uart(self.raw, buf.as_mut_ptr(), buf.len() as u32, &mut lost) };
        out.extend_from_slice(&buf[..n as usize]);
        u64::from(lost)
    }

    /// simavr's own warnings and errors about this MCU since the last call.
    pub fn take_log(&mut self) -> String {
        let mut buf = [0u8; 2048];
        // SAFETY: `buf` is writable for its length, as passed.
        let n = unsafe { hb_avr_take_log(self.raw, buf.as_mut_ptr().cast(), buf.len() as u32) };
        String::from_utf8_lossy(&buf[..n as usize])
            .trim_end()
            .to_string()
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        // SAFETY: `raw` came from hb_avr_new and is freed once, here; then the bridge, which
        // no callback can reach any more.
        unsafe {
            hb_avr_free(self.raw);
            if !self.bridge.is_null() {
                drop(Box::from_raw(self.bridge));
            }
        }
    }
}
