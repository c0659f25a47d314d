
#ifndef PYTHONFMU_PYTHONSTATE_HPP
#define PYTHONFMU_PYTHONSTATE_HPP

#include "IPyState.hpp"
#include <Python.h>
#include <condition_variable>
#include <cstdlib>
#include <dlfcn.h>
#include <fstream>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>

namespace pythonfmu
{
    class PyState : public IPyState
    {
    public:
        PyState()
            : _initDeinitPyThread_{ &PyState::Worker, this }
        {
            auto lock = std::unique_lock{ mutex_ };
            conditionalVariable_.wait(lock, [&] { return consructed_; });
        }

        // ehsm: true when this library started the interpreter (a C or C++ host), false in a Python host.
        bool ownsInterpreter() const { return ownsInterpreter_; }

        // ehsm: why the interpreter could not be started (empty when it runs).
        const std::string& initError() const { return initError_; }

        ~PyState() override
        {
            {
                auto const lock = std::lock_guard{ mutex_ };
                destroyRequested_ = true;
            }
            conditionalVariable_.notify_one();
            if (_initDeinitPyThread_.joinable()) _initDeinitPyThread_.join();
        }

    private:

        // In accordance to the documentation https://docs.python.org/3/c-api/init.html#c.Py_FinalizeEx 
        // the Py_Initialize/Py_Finalize should be called from the same
        // thread. The FMI standard allows to call fmi functions from different threads, also different threads
        // could be used for loading unloading the FMU libraries. There is a deadlock, when the simulation tool 
        // unloads the FMU library from the thread which is differs from the thread where the Py_Initialize was called.
        // Create a new thread which is used for calling Py_Initialize and Py_Deinitialize. The thread waits for
        // notification from destructor and then calls Py_Deinitialize.

        // ehsm: the prefix of the standard library that belongs to the libpython loaded (PREFIX/lib/pythonX.Y/os.py
        // next to PREFIX/lib/libpythonX.Y.so, or one folder up for a multiarch one such as Debian's
        // /usr/lib/x86_64-linux-gnu); empty if neither exists. Without it, Python would derive its prefix from the
        // host program's location or from a "python3" found on PATH, which may be another installation.
        static std::string standardLibraryHome(const std::string& libpython)
        {
            const std::string version = "python" + std::to_string(PY_MAJOR_VERSION) + "." + std::to_string(PY_MINOR_VERSION);
            std::string dir = libpython.substr(0, libpython.find_last_of('/'));
            for (int up = 0; up < 2 && !dir.empty(); ++up) {
                if (std::ifstream(dir + "/" + version + "/os.py").good()) {
                    return dir.substr(0, dir.find_last_of('/'));
                }
                dir = dir.substr(0, dir.find_last_of('/'));
            }
            return {};
        }

        void Worker()
        {
            // It will be nullptr in case when some other tool already called Py_IsInitialized.
            // There is no need to call Py_Finalize thus, this thread can exit ASAP.
            // ehsm: a host that is not Python gets an interpreter configured for a library: libpython's symbols made
            // global first (extension modules such as numpy's resolve them from the global scope, and the host loaded
            // this library, hence libpython, with RTLD_LOCAL), no `site` import (the FMU's search order, applied
            // by ehsm_fmi/fmu_site.py, decides which site-packages it sees), no signal handlers taken from the host.
            auto const mainPyThread = [this]() -> PyThreadState* {
                auto const justInitialized = !Py_IsInitialized();
                if (justInitialized) {
                    PyConfig config;
                    PyConfig_InitPythonConfig(&config);
                    Dl_info info{};
                    if (dladdr(reinterpret_cast<void*>(&Py_InitializeFromConfig), &info) && info.dli_fname) {
                        dlopen(info.dli_fname, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
                        const std::string home = standardLibraryHome(info.dli_fname);
                        if (!home.empty() && std::getenv("PYTHONHOME") == nullptr) {
                            PyConfig_SetBytesString(&config, &config.home, home.c_str());
                        }
                    }
                    config.site_import = 0;
                    config.install_signal_handlers = 0;
                    config.parse_argv = 0;
                    PyStatus status = Py_InitializeFromConfig(&config);
                    PyConfig_Clear(&config);
                    if (PyStatus_Exception(status)) {
                        initError_ = std::string("cannot start the Python interpreter (") + PY_VERSION + "): " +
                            (status.func ? std::string(status.func) + ": " : std::string()) +
                            (status.err_msg ? status.err_msg : "unknown error");
                        return nullptr;
                    }
                    ownsInterpreter_ = true;
                    // ehsm: threading imported on this thread, the one that finalises, so that its main thread is
                    // this one. Imported first on a host thread (the model's import), that thread would be its main
                    // thread, and Py_Finalize would wait for its thread state to end: a state kept for a host
                    // thread (PySlaveInstance.cpp, keepThreadState) never ends before, a deadlock at exit.
                    PyObject* threading = PyImport_ImportModule("threading");
                    if (threading == nullptr) PyErr_Clear();
                    Py_XDECREF(threading);
                    return PyEval_SaveThread();
                }
                return nullptr;
                }();

                {
                    auto const lock = std::lock_guard{ mutex_ };
                    consructed_ = true;
                }
                conditionalVariable_.notify_one();

                if (nullptr != mainPyThread) {
                    auto lock = std::unique_lock{ mutex_ };
                    conditionalVariable_.wait(lock, [&] { return destroyRequested_; });

                    PyEval_RestoreThread(mainPyThread);
                    Py_Finalize();
                }
        }

        bool ownsInterpreter_ = false;
        std::string initError_;
        bool consructed_ = false;
        bool destroyRequested_ = false;
        std::condition_variable conditionalVariable_;
        std::mutex mutex_;
        std::thread _initDeinitPyThread_;
    };

} // namespace pythonfmu

#endif //PYTHONFMU_PYTHONSTATE_HPP
