// Installs a state sampler allocator on a state space of PyPI ompl (OMPL 2.0), whose Python bindings do not bind
// StateSpace::setStateSamplerAllocator. OMPL 2.0's own function is looked up in its libompl.so (dlsym) and called
// with a std::function built here; only std::function and std::shared_ptr cross, whose layout is the same in both
// libstdc++ ABIs. No OMPL header is included: this file must not see Debian's OMPL 1.5, which the core links.
#include <dlfcn.h>

#include <cstdio>

#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace ompl
{
    namespace base
    {
        class StateSpace;
        class StateSampler;
    }  // namespace base
}  // namespace ompl

namespace
{
    using Allocator = std::function<std::shared_ptr<ompl::base::StateSampler>(const ompl::base::StateSpace *)>;
    using SetAllocator = void (*)(ompl::base::StateSpace *, const Allocator &);
    // ompl::base::StateSpace::setStateSamplerAllocator(std::function<...> const&)
    constexpr const char *kSetAllocator =
        "_ZN4ompl4base10StateSpace24setStateSamplerAllocatorERKSt8functionIFSt10shared_ptrINS0_12StateSamplerEEPKS1_EE";
}  // namespace

extern "C"
{
    /// Calls back into Rust, which takes the GIL. `make` returns the C++ StateSampler of a new Python sampler and
    /// a strong reference to it in `owner`, or null with a message in `error` when the Python allocator failed.
    /// `release` drops a strong reference (the allocator's context, or a sampler's owner).
    struct RmplanSamplerCallbacks
    {
        void *context;
        void *(*make)(void *context, void **owner, char *error, unsigned long error_size);
        void (*release)(void *object);
    };

    /// 0 on success; otherwise an error message is written into `error` (of `error_size` bytes).
    int rmplan_set_state_sampler_allocator(const char *libompl, void *space, RmplanSamplerCallbacks callbacks,
                                           char *error, unsigned long error_size)
    {
        auto fail = [&](const std::string &message) {
            std::snprintf(error, error_size, "%s", message.c_str());
            callbacks.release(callbacks.context);
            return 1;
        };
        void *library = dlopen(libompl, RTLD_NOW | RTLD_NOLOAD);
        if (library == nullptr)
            return fail(std::string("PyPI ompl's library is not loaded: ") + libompl);
        auto set = reinterpret_cast<SetAllocator>(dlsym(library, kSetAllocator));
        dlclose(library);  // still loaded by ompl's extension module
        if (set == nullptr)
            return fail("StateSpace::setStateSamplerAllocator is not in PyPI ompl's library");
        std::shared_ptr<void> context(callbacks.context, callbacks.release);
        auto make = callbacks.make;
        auto release = callbacks.release;
        Allocator allocator = [context, make, release](const ompl::base::StateSpace *) {
            void *owner = nullptr;
            char message[1024] = "";
            void *sampler = make(context.get(), &owner, message, sizeof message);
            if (sampler == nullptr)
                throw std::runtime_error(std::string("state sampler allocator: ") + message);
            // The Python object owns the C++ sampler: OMPL's last reference drops the Python one.
            return std::shared_ptr<ompl::base::StateSampler>(static_cast<ompl::base::StateSampler *>(sampler),
                                                             [owner, release](ompl::base::StateSampler *) { release(owner); });
        };
        try
        {
            set(static_cast<ompl::base::StateSpace *>(space), allocator);
        }
        catch (const std::exception &e)
        {
            std::snprintf(error, error_size, "%s", e.what());
            return 1;
        }
        return 0;
    }
}
