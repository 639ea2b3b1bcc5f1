//! Compiles the one C++ file of the binding (`cpp/sampler_allocator.cpp`), which calls into PyPI ompl's OMPL 2.0
//! at run time (dlsym) and so links nothing of it.

fn main() {
    cc::Build::new().cpp(true).std("c++17").file("cpp/sampler_allocator.cpp").compile("rmplan_python_cpp");
    println!("cargo:rerun-if-changed=cpp");
}
