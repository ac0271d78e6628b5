//! `hilbench-cabi-host LIB SEED PARAMS`: a C ABI controller library in its own process, speaking
//! the stdio controller protocol (`hilbench_dut::external::cabi_host`).

fn main() {
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    std::process::exit(hilbench_dut::external::cabi_host::host_main(&args));
}
