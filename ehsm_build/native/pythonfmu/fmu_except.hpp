
#ifndef PYTHONFMU_FMU_EXCEPT_HPP
#define PYTHONFMU_FMU_EXCEPT_HPP

#include <stdexcept>
#include <string>

namespace pythonfmu {

    class fatal_error final : public std::runtime_error {
    public:
        explicit fatal_error(const std::string &msg) : std::runtime_error(msg) {}
    };

    // ehsm: a status other than OK returned by the Python method (an Fmi2Status), its messages already logged.
    class status_error final : public std::runtime_error {
    public:
        explicit status_error(int status) : std::runtime_error("status returned by the Python model"), status(status) {}
        int status;
    };


}// namespace pythonfmu

#endif//PYTHONFMU_FMU_EXCEPT_HPP
