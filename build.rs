//! Builds the C++ OMPL/FCL shim (`cpp/`, public headers in `include/`) through the cxx bridge in `src/ffi.rs`.
//! Debian's `libompl-dev` 1.5 names Boost libraries in its pkg-config file that are not installed, so the
//! libraries are linked by name instead.
//!
//! With the command line (feature `cli`) it also finds three.js for `rmplan view`, which bundles it into each HTML
//! file so the view opens offline: Debian's `libjs-three` (or the file named by `RMPLAN_THREE_JS`, its licence by
//! `RMPLAN_THREE_JS_LICENSE`). The library, its C++ archive and the Python module do not need it.

fn main() {
    // First, so that a missing package stops the build before the C++ compiles.
    if std::env::var_os("CARGO_FEATURE_CLI").is_some() {
        find_three_js();
    }
    let sources = [
        "cpp/Robot.cpp",
        "cpp/JointStateSpace.cpp",
        "cpp/ReflectedMassObjective.cpp",
        "cpp/SafeTimeObjective.cpp",
        "cpp/ClikSolver.cpp",
        "cpp/ClikStateSampler.cpp",
        "cpp/TipPositionGoal.cpp",
        "cpp/TipPoseGoal.cpp",
        "cpp/RRTstarRM.cpp",
        "cpp/Scene.cpp",
        "cpp/session.cpp",
        "cpp/collision_checker.cpp",
    ];
    cxx_build::bridge("src/ffi.rs")
        .files(sources)
        .include("include")
        .include("/usr/include/ompl-1.5")
        .include("/usr/include/eigen3")
        .std("c++17")
        .flag_if_supported("-Wno-deprecated-copy")
        .flag_if_supported("-Wno-unused-parameter")
        .compile("rmplan_cpp");
    println!("cargo:rustc-link-lib=dylib=ompl");
    println!("cargo:rustc-link-lib=dylib=fcl");
    for path in ["src/ffi.rs", "cpp", "include"] {
        println!("cargo:rerun-if-changed={path}");
    }
}

/// Point `RMPLAN_THREE_JS_FILE` and `RMPLAN_THREE_JS_LICENSE_FILE` (read by `include_str!` in `src/cli/view.rs`) at
/// three.js and its licence, or stop the build with one line that names the package.
fn find_three_js() {
    let files = [
        ("RMPLAN_THREE_JS", "/usr/share/javascript/three/three.min.js", "RMPLAN_THREE_JS_FILE"),
        ("RMPLAN_THREE_JS_LICENSE", "/usr/share/doc/libjs-three/copyright", "RMPLAN_THREE_JS_LICENSE_FILE"),
    ];
    for (override_var, default, exported) in files {
        println!("cargo:rerun-if-env-changed={override_var}");
        let path = std::env::var(override_var).unwrap_or_else(|_| default.to_string());
        if !std::path::Path::new(&path).is_file() {
            eprintln!(
                "error: {path} not found: `rmplan view` bundles three.js; install Debian's libjs-three \
                 (apt-get install libjs-three) or set {override_var}"
            );
            std::process::exit(1);
        }
        println!("cargo:rerun-if-changed={path}");
        println!("cargo:rustc-env={exported}={path}");
    }
}
