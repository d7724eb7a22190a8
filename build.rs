//! Embeds an rpath to the libpython of the interpreter that pyo3 builds against
//! (`PYO3_PYTHON`, the project's `.venv/bin/python`), so the binary and the tests find
//! the matching libpython at run time without `LD_LIBRARY_PATH`.
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    let python = std::env::var("PYO3_PYTHON").unwrap_or_else(|_| "python3".into());
    let out = Command::new(&python)
        .args(["-c", "import sysconfig; print(sysconfig.get_config_var('LIBDIR'))"])
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let libdir = String::from_utf8_lossy(&o.stdout).trim().to_string();
            println!("cargo:rustc-link-arg=-Wl,-rpath,{libdir}");
        }
        _ => println!(
            "cargo:warning=could not run {python} to find libpython; run `make venv` first"
        ),
    }
}
