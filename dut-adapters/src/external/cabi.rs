//! A controller built as a C ABI shared library: firmware control code compiled for the host.
//!
//! The contract is `dut-adapters/c/hilbench_dut.h` (versioning, ownership, threading, return
//! codes; `docs/c-abi.md` walks through it). [`CabiDut::load`] opens the library, checks its ABI
//! version and symbols, and calls `hb_init` with the trial's parameters and seed; every
//! [`Controller::step`] is one `hb_step`; dropping the adapter calls `hb_shutdown` exactly once.
//! Build one per trial.
//!
//! Everything the library hands back is checked before the harness uses it: the frame count
//! against the room offered, each frame's DLC, id width, flags and reserved bytes; a nonzero
//! return code becomes [`ControllerError::Crashed`] with the code and the library's own text for
//! it. What cannot be checked is memory safety: a library that writes out of bounds or crashes
//! takes the harness process with it (run such code as a child process instead).
//!
//! ```no_run
//! use hilbench_dut::external::cabi::CabiDut;
//! use hilbench_core::Controller;
//! let dut = CabiDut::load("target/libservo_pi.so".as_ref(), "kp=2 ki=0.5", 1)?;
//! println!("{}", dut.info().name);
//! # Ok::<(), hilbench_dut::external::cabi::CabiError>(())
//! ```

// The foreign calls need unsafe; this module is the only place in the crate that has it.
#![allow(unsafe_code)]

use hilbench_core::can::id_from_raw;
use hilbench_core::{
    CanFrame, Capabilities, Controller, ControllerError, DutInfo, Frame, Outbox, SimTime, Step,
    TimedFrame,
};
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::{Path, PathBuf};

/// The `HB_ABI_VERSION` this adapter speaks (`hilbench_dut.h`).
pub const ABI_VERSION: u32 = 1;

/// Frames offered to `hb_step` per call (the header promises at least `HB_TX_CAP_MIN` = 16).
pub const TX_CAP: usize = 64;

/// `hb_frame.flags`: a 29-bit extended id.
pub const FLAG_EXTENDED: u8 = 0x01;
/// `hb_frame.flags`: a remote (RTR) frame.
pub const FLAG_REMOTE: u8 = 0x02;

/// The header's `hb_frame`: 24 bytes, no implicit padding.
#[repr(C)]
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub struct HbFrame {
    /// Identifier: 11 bits, or 29 with [`FLAG_EXTENDED`].
    pub id: u32,
    /// [`FLAG_EXTENDED`] | [`FLAG_REMOTE`].
    pub flags: u8,
    /// Data length, 0..=8.
    pub dlc: u8,
    /// Zero.
    pub reserved: [u8; 2],
    /// Payload; bytes past `dlc` are zero in received frames.
    pub data: [u8; 8],
    /// Received frames: when the frame came off the wire, ns since the trial's start.
    pub t_ns: u64,
}

// The layout the header documents; a change here is an ABI break.
const _: () = {
    assert!(std::mem::size_of::<HbFrame>() == 24);
    assert!(std::mem::align_of::<HbFrame>() == 8);
    assert!(std::mem::offset_of!(HbFrame, flags) == 4);
    assert!(std::mem::offset_of!(HbFrame, dlc) == 5);
    assert!(std::mem::offset_of!(HbFrame, data) == 8);
    assert!(std::mem::offset_of!(HbFrame, t_ns) == 16);
};

impl HbFrame {
    /// A received frame as the library sees it.
    pub fn from_timed(f: &TimedFrame) -> Self {
        let mut flags = 0;
        if f.frame.is_extended() {
            flags |= FLAG_EXTENDED;
        }
        if f.frame.is_remote_frame() {
            flags |= FLAG_REMOTE;
        }
        HbFrame {
            id: f.frame.raw_id(),
            flags,
            dlc: f.frame.dlc() as u8,
            reserved: [0; 2],
            data: *f.frame.raw_data(),
            t_ns: f.t.as_nanos(),
        }
    }

    /// The frame the library asked to send, or why it is not a valid CAN frame.
    pub fn to_frame(&self) -> Result<CanFrame, String> {
        if self.flags & !(FLAG_EXTENDED | FLAG_REMOTE) != 0 {
            return Err(format!(
                "flags {:#04x} has bits other than EXTENDED (0x01) and REMOTE (0x02)",
                self.flags
            ));
        }
        if self.reserved != [0; 2] {
            return Err(format!("reserved bytes {:?} are not zero", self.reserved));
        }
        if self.dlc > 8 {
            return Err(format!("dlc {} is not in 0..=8", self.dlc));
        }
        let id =
            id_from_raw(self.id, self.flags & FLAG_EXTENDED != 0).map_err(|e| e.to_string())?;
        let n = usize::from(self.dlc);
        let frame = if self.flags & FLAG_REMOTE != 0 {
            CanFrame::new_remote(id, n)
        } else {
            CanFrame::new(id, &self.data[..n])
        };
        frame.ok_or_else(|| format!("dlc {} is not in 0..=8", self.dlc))
    }
}

/// Why a C ABI controller could not be loaded or started.
#[derive(Debug, thiserror::Error)]
pub enum CabiError {
    /// The file could not be opened as a shared library.
    #[error("{}: cannot load the C ABI controller: {source}", path.display())]
    Open {
        /// The library.
        path: PathBuf,
        /// What the dynamic loader said.
        #[source]
        source: libloading::Error,
    },
    /// A required symbol is missing.
    #[error("{}: the C ABI controller has no `{symbol}` (hilbench_dut.h requires it): {source}", path.display())]
    MissingSymbol {
        /// The library.
        path: PathBuf,
        /// The symbol.
        symbol: &'static str,
        /// What the dynamic loader said.
        #[source]
        source: libloading::Error,
    },
    /// The library was built against another version of the header.
    #[error("{}: hb_abi_version() = {found}, this harness speaks {expected}: rebuild it against this hilbench_dut.h", path.display())]
    AbiVersion {
        /// The library.
        path: PathBuf,
        /// What it returned.
        found: u32,
        /// [`ABI_VERSION`].
        expected: u32,
    },
    /// The parameters cannot be passed as the header's `key=value` string.
    #[error("{table}: {message}")]
    Params {
        /// `dut.gains[0]`, `dut.params`, or `params`.
        table: String,
        /// What is wrong.
        message: String,
    },
    /// `hb_init` failed.
    #[error("{}: hb_init(\"{params}\") returned {code}{}", path.display(), text.as_ref().map(|t| format!(": {t}")).unwrap_or_default())]
    Init {
        /// The library.
        path: PathBuf,
        /// The parameters passed.
        params: String,
        /// The return code.
        code: i32,
        /// The library's `hb_strerror(code)`, when it has one.
        text: Option<String>,
    },
}

type AbiVersionFn = unsafe extern "C" fn() -> u32;
type StrFn = unsafe extern "C" fn() -> *const c_char;
type InitFn = unsafe extern "C" fn(*const c_char, u64, *mut *mut c_void) -> c_int;
type StepFn = unsafe extern "C" fn(
    *mut c_void,
    u64,
    *const HbFrame,
    usize,
    *mut HbFrame,
    usize,
    *mut usize,
) -> c_int;
type ShutdownFn = unsafe extern "C" fn(*mut c_void);
type StrerrorFn = unsafe extern "C" fn(c_int) -> *const c_char;

/// The longest name, version or error text taken from the library, in bytes.
const MAX_TEXT: usize = 256;

/// Copies a library-owned C string, bounded, lossily decoded; `None` for a null pointer.
///
/// # Safety
/// `p` is null or points to a NUL-terminated string that stays valid during the call.
unsafe fn text(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: non-null, and NUL-terminated by the caller's contract (hilbench_dut.h: strings the
    // library returns are static and NUL-terminated).
    let s = unsafe { CStr::from_ptr(p) }.to_string_lossy();
    let mut s = s.into_owned();
    if s.len() > MAX_TEXT {
        let mut end = MAX_TEXT;
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        s.truncate(end);
    }
    Some(s)
}

/// A C ABI controller for one trial.
pub struct CabiDut {
    path: PathBuf,
    name: String,
    version: Option<String>,
    ctx: *mut c_void,
    step_fn: StepFn,
    shutdown_fn: ShutdownFn,
    strerror_fn: Option<StrerrorFn>,
    rx: Vec<HbFrame>,
    tx: Vec<HbFrame>,
    // Dropped last (after `Drop::drop` has shut the context down): the function pointers above
    // point into it.
    _lib: libloading::Library,
}

impl std::fmt::Debug for CabiDut {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CabiDut")
            .field("path", &self.path)
            .field("name", &self.name)
            .field("version", &self.version)
            .finish_non_exhaustive()
    }
}

/// Looks up a required symbol and copies the function pointer out.
fn required<T: Copy>(
    lib: &libloading::Library,
    path: &Path,
    symbol: &'static str,
) -> Result<T, CabiError> {
    // SAFETY: `T` is the function type hilbench_dut.h gives this symbol; the pointer is only used
    // while `lib` is loaded (CabiDut keeps the Library alive for as long as it holds the pointer).
    let sym = unsafe { lib.get::<T>(symbol.as_bytes()) };
    sym.map(|s| *s).map_err(|source| CabiError::MissingSymbol {
        path: path.to_path_buf(),
        symbol,
        source,
    })
}

/// Looks up an optional symbol.
fn optional<T: Copy>(lib: &libloading::Library, symbol: &str) -> Option<T> {
    // SAFETY: as in `required`.
    unsafe { lib.get::<T>(symbol.as_bytes()) }.ok().map(|s| *s)
}

impl CabiDut {
    /// Loads the library at `path` and starts a controller with `params` (the header's
    /// `key=value` string, see [`params_string`]) and the trial's `seed`.
    pub fn load(path: &Path, params: &str, seed: u64) -> Result<Self, CabiError> {
        let c_params = CString::new(params).map_err(|_| CabiError::Params {
            table: "params".into(),
            message: "contains a NUL byte".into(),
        })?;
        // SAFETY: loading runs the library's initialisers; a controller library is trusted code
        // of the user's own, exactly as a firmware image would be (hilbench_dut.h).
        let lib = unsafe { libloading::Library::new(path) }.map_err(|source| CabiError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        let abi: AbiVersionFn = required(&lib, path, "hb_abi_version")?;
        let name_fn: StrFn = required(&lib, path, "hb_name")?;
        let init_fn: InitFn = required(&lib, path, "hb_init")?;
        let step_fn: StepFn = required(&lib, path, "hb_step")?;
        let shutdown_fn: ShutdownFn = required(&lib, path, "hb_shutdown")?;
        let version_fn: Option<StrFn> = optional(&lib, "hb_version");
        let strerror_fn: Option<StrerrorFn> = optional(&lib, "hb_strerror");
        // SAFETY: hb_abi_version takes nothing and returns a value (header contract).
        let found = unsafe { abi() };
        if found != ABI_VERSION {
            return Err(CabiError::AbiVersion {
                path: path.to_path_buf(),
                found,
                expected: ABI_VERSION,
            });
        }
        // SAFETY: hb_name returns a static NUL-terminated string or null (header contract).
        let name = unsafe { text(name_fn()) }.unwrap_or_else(|| "unnamed".into());
        // SAFETY: as for hb_name.
        let version = version_fn.and_then(|f| unsafe { text(f()) });
        let mut ctx: *mut c_void = std::ptr::null_mut();
        // SAFETY: `c_params` is NUL-terminated and outlives the call; `ctx` is a valid place for
        // the library to write its context pointer.
        let code = unsafe { init_fn(c_params.as_ptr(), seed, &mut ctx) };
        if code != 0 {
            return Err(CabiError::Init {
                path: path.to_path_buf(),
                params: params.into(),
                code,
                text: strerror(strerror_fn, code),
            });
        }
        Ok(CabiDut {
            path: path.to_path_buf(),
            name,
            version,
            ctx,
            step_fn,
            shutdown_fn,
            strerror_fn,
            rx: Vec::new(),
            tx: vec![HbFrame::default(); TX_CAP],
            _lib: lib,
        })
    }

    /// The library's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// The library's text for `code`, if it has `hb_strerror` and knows the code.
fn strerror(f: Option<StrerrorFn>, code: c_int) -> Option<String> {
    // SAFETY: hb_strerror takes any int and returns a static string or null (header contract).
    f.and_then(|f| unsafe { text(f(code)) })
}

impl Drop for CabiDut {
    fn drop(&mut self) {
        // SAFETY: `ctx` came from a successful hb_init of this library, which is still loaded
        // (`_lib` drops after this), and is shut down exactly once, here.
        unsafe { (self.shutdown_fn)(self.ctx) };
    }
}

impl Controller for CabiDut {
    fn info(&self) -> DutInfo {
        DutInfo {
            name: self.name.clone(),
            transport: format!("C ABI ({})", self.path.display()),
            version: self.version.clone(),
        }
    }

    fn step(
        &mut self,
        now: SimTime,
        rx: &[TimedFrame],
        tx: &mut Outbox,
    ) -> Result<Step, ControllerError> {
        self.rx.clear();
        self.rx.extend(rx.iter().map(HbFrame::from_timed));
        // Fresh slots each step, so a frame the library leaves half-written fails validation
        // instead of repeating an old one.
        self.tx.fill(HbFrame::default());
        let mut n_tx: usize = 0;
        let rx_ptr = if self.rx.is_empty() {
            std::ptr::null()
        } else {
            self.rx.as_ptr()
        };
        // SAFETY: `ctx` is this library's live context; `rx_ptr` points to `self.rx.len()`
        // initialised frames (or is null with a count of 0); `self.tx` has room for `TX_CAP`
        // frames; `n_tx` is a valid place for the count. None of the buffers is kept past the
        // call (header: ownership).
        let code = unsafe {
            (self.step_fn)(
                self.ctx,
                now.as_nanos(),
                rx_ptr,
                self.rx.len(),
                self.tx.as_mut_ptr(),
                TX_CAP,
                &mut n_tx,
            )
        };
        if code != 0 {
            let text = strerror(self.strerror_fn, code)
                .map(|t| format!(" ({t})"))
                .unwrap_or_default();
            return Err(ControllerError::Crashed(format!(
                "{} ({}): hb_step returned {code}{text} at t = {:.6} s",
                self.name,
                self.path.display(),
                now.as_secs_f64()
            )));
        }
        if n_tx > TX_CAP {
            return Err(ControllerError::Protocol(format!(
                "{} ({}): hb_step reported {n_tx} frames to send, more than tx_cap = {TX_CAP}",
                self.name,
                self.path.display()
            )));
        }
        for (i, f) in self.tx[..n_tx].iter().enumerate() {
            let frame = f.to_frame().map_err(|why| {
                ControllerError::Protocol(format!(
                    "{} ({}): hb_step frame {i} (id {:#x}): {why}",
                    self.name,
                    self.path.display(),
                    f.id
                ))
            })?;
            tx.push(frame);
        }
        Ok(Step::ON_TIME)
    }

    fn capabilities(&self) -> Capabilities {
        super::capabilities::CABI_IN_PROCESS
    }
}

/// Renders parameter tables as the header's `key=value` string, in table order: e.g. a
/// `[[dut.gains]]` entry and `[dut.params]` give `"kp=2.0 ki=0.5 ts_s=0.005"`.
///
/// Floats are written in Rust's shortest round-trip form, so `strtod` reads back the exact
/// double. Integers and booleans are written as they are; strings only if they have no
/// whitespace or NUL. Arrays and tables are refused, naming the table and key.
pub fn params_string(tables: &[(&str, &toml::Table)]) -> Result<String, CabiError> {
    let mut out = String::new();
    for (name, table) in tables {
        for (key, value) in table.iter() {
            let bad = |message: String| CabiError::Params {
                table: format!("{name}.{key}"),
                message,
            };
            if key.is_empty() || key.contains(|c: char| c.is_whitespace() || c == '=' || c == '\0')
            {
                return Err(bad(
                    "a key passed to a C ABI controller cannot contain whitespace, `=` or NUL"
                        .into(),
                ));
            }
            let v = match value {
                toml::Value::Float(x) => format!("{x:?}"),
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                toml::Value::String(s)
                    if !s.is_empty() && !s.contains(|c: char| c.is_whitespace() || c == '\0') =>
                {
                    s.clone()
                }
                toml::Value::String(_) => {
                    return Err(bad(
                        "a string passed to a C ABI controller must be non-empty, without whitespace or NUL"
                            .into(),
                    ))
                }
                other => {
                    return Err(bad(format!(
                        "a {} cannot be passed to a C ABI controller (numbers, booleans and strings only)",
                        other.type_str()
                    )))
                }
            };
            if !out.is_empty() {
                out.push(' ');
            }
            out.push_str(key);
            out.push('=');
            out.push_str(&v);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hilbench_core::ExtendedId;

    fn timed(frame: CanFrame, t_ns: u64) -> TimedFrame {
        TimedFrame {
            t: SimTime::from_nanos(t_ns),
            frame,
        }
    }

    #[test]
    fn frames_cross_the_abi_both_ways() {
        let ext = ExtendedId::new(0x1234_5678).expect("29 bits");
        for (frame, flags) in [
            (CanFrame::standard(0x110, &[0xde, 0xad]).expect("frame"), 0),
            (
                CanFrame::new(ext, &[1, 2, 3, 4, 5, 6, 7, 8]).expect("frame"),
                FLAG_EXTENDED,
            ),
            (
                CanFrame::new_remote(ext, 3).expect("frame"),
                FLAG_EXTENDED | FLAG_REMOTE,
            ),
        ] {
            let h = HbFrame::from_timed(&timed(frame, 42));
            assert_eq!(
                (h.flags, h.t_ns, usize::from(h.dlc)),
                (flags, 42, frame.dlc())
            );
            assert_eq!(h.to_frame(), Ok(frame));
        }
    }

    #[test]
    fn invalid_frames_are_named() {
        let ok = HbFrame {
            id: 0x7ff,
            dlc: 2,
            ..HbFrame::default()
        };
        assert!(ok.to_frame().is_ok());
        let cases = [
            (HbFrame { id: 0x800, ..ok }, "exceeds 11 bits"),
            (
                HbFrame {
                    id: 0x2000_0000,
                    flags: FLAG_EXTENDED,
                    ..ok
                },
                "exceeds 29 bits",
            ),
            (HbFrame { dlc: 9, ..ok }, "dlc 9"),
            (HbFrame { flags: 0x04, ..ok }, "flags 0x04"),
            (
                HbFrame {
                    reserved: [0, 1],
                    ..ok
                },
                "reserved",
            ),
        ];
        for (f, why) in cases {
            let e = f.to_frame().expect_err("invalid");
            assert!(e.contains(why), "{e} lacks {why}");
        }
    }

    #[test]
    fn bytes_past_the_dlc_are_not_sent() {
        let f = HbFrame {
            id: 0x20,
            dlc: 1,
            data: [9; 8],
            ..HbFrame::default()
        };
        let frame = f.to_frame().expect("valid");
        assert_eq!(frame.raw_data(), &[9, 0, 0, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn params_render_as_key_value_pairs() {
        let gains: toml::Table = toml::from_str("kp = 1.2\nki = 0.1").expect("toml");
        let params: toml::Table =
            toml::from_str("anti_windup = false\nts_s = 1e-7\nn = 3\nmode = \"fast\"")
                .expect("toml");
        let s = params_string(&[("dut.gains[0]", &gains), ("dut.params", &params)]).expect("ok");
        // Tables in the order given (key order within a table is the toml map's); every float
        // reads back to the same double.
        let tokens: Vec<&str> = s.split(' ').collect();
        let (first, second) = tokens.split_at(2);
        fn sorted<'a>(t: &[&'a str]) -> Vec<&'a str> {
            let mut t = t.to_vec();
            t.sort_unstable();
            t
        }
        assert_eq!(sorted(first), ["ki=0.1", "kp=1.2"]);
        assert_eq!(
            sorted(second),
            ["anti_windup=false", "mode=fast", "n=3", "ts_s=1e-7"]
        );
        for (k, x) in [("ki", 0.1), ("kp", 1.2), ("ts_s", 1e-7)] {
            let v = s
                .split(' ')
                .find_map(|kv| kv.strip_prefix(&format!("{k}=")))
                .expect("present");
            assert_eq!(v.parse::<f64>().expect("number").to_bits(), f64::to_bits(x));
        }
        let bad: toml::Table = toml::from_str("kp = [1, 2]").expect("toml");
        let e = params_string(&[("dut.gains[3]", &bad)]).expect_err("array");
        assert!(e.to_string().contains("dut.gains[3].kp"), "{e}");
        let bad: toml::Table = toml::from_str("name = \"two words\"").expect("toml");
        assert!(params_string(&[("dut.params", &bad)]).is_err());
    }
}
