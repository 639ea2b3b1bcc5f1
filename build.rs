//! Builds the C++ OMPL/FCL shim (`cpp/`, public headers in `include/`) through the cxx bridge in `src/ffi.rs`.
//! Debian's `libompl-dev` 1.5 names Boost libraries in its pkg-config file that are not installed, so the
//! libraries are linked by name instead.

fn main() {
    let sources = [
        "cpp/Robot.cpp",
        "cpp/JointStateSpace.cpp",
        "cpp/ReflectedMassObjective.cpp",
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
