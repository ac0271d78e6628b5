//! With the `avr` feature: compiles `c/avr_shim.c` (the adapter's layer over libsimavr) and
//! links the system simavr (`apt-get install libsimavr-dev libelf-dev`). Without it: nothing.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if std::env::var_os("CARGO_FEATURE_AVR").is_none() {
        return;
    }
    println!("cargo:rerun-if-changed=c/avr_shim.c");
    #[cfg(feature = "avr")]
    {
        cc::Build::new()
            .file("c/avr_shim.c")
            .include("/usr/include/simavr")
            .warnings(true)
            .compile("hilbench_avr_shim");
    }
    println!("cargo:rustc-link-lib=simavr");
    println!("cargo:rustc-link-lib=elf");
}
