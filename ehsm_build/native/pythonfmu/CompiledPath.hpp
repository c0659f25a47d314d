// ehsm: the compiled call path of an FMU instance (issue 34), shared by the FMI 2.0 and FMI 3.0 wrappers.
//
// Setting inputs, reading outputs and taking a step run here, on the subsystem's frame (ehsm_physics/frame.py), and
// in the subsystem kind's compiled step, a numba cfunc called by address, without the interpreter or the GIL. The
// Python model (ehsm_fmi/core.py) stays the reference: it grants the path with `_compiled_path()` (the frame's
// addresses, the entry points, the step sizes it allows and a table of the value references the path may touch),
// and only while a step could change nothing the path does not know: initialised, not terminated, no value
// refused, a step size the model's own check has nothing to say about. The wrapper asks again after every call that
// entered Python (`refresh`), with the GIL held; until then the addresses stay valid, as only such a call can
// replace the model's frame.
//
// Everything the path does not take goes to Python, which answers it as before: a value reference it does not
// know, a value not finite or out of range, a step of a size not granted, a step or an output update that fails
// (both leave the frame as it was, and the Python step then says why), an output not finite.
// `EHSM_FMU_CALL_PATH=python` in the host's environment at instantiation keeps every call on the Python path.
#pragma once

#include <Python.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace ehsm
{

class CompiledPath
{
public:
    using Entry = int32_t (*)(double, double, double*, int64_t*);
    static constexpr int32_t OK = 1;
    enum Kind : uint8_t { NONE = 0, INPUT = 1, OUTPUT = 2, READ_ONLY = 3 };

    // Ask the model again (the GIL held). Any surprise turns the path off: the Python path is always right. False
    // from the model means never (the Python path chosen, or a kind without a compiled step): not asked again until
    // `fresh` (a new model after fmi2Reset / fmi3Reset).
    void refresh(PyObject* instance)
    {
        on_ = false;
        if (never_) return;
        PyObject* grant = PyObject_CallMethod(instance, "_compiled_path", nullptr);
        if (grant == nullptr) {
            PyErr_Clear();
            return;
        }
        if (grant == Py_False) {
            never_ = true;
        } else if (grant != Py_None && !parse(grant)) {
            PyErr_Clear();
        }
        Py_DECREF(grant);
    }

    // The model was made again: ask it afresh.
    void fresh(PyObject* instance)
    {
        never_ = false;
        refresh(instance);
    }

    // The model is released: nothing here may be used any more.
    void off() { on_ = false; }

    // fmi2SetReal / fmi3SetFloat64 of inputs only, every value finite and in its range; else false (Python's).
    bool set(const unsigned int* vr, std::size_t nvr, const double* values)
    {
        if (!on_) return false;
        for (std::size_t k = 0; k < nvr; ++k) {
            const unsigned int r = vr[k];
            if (r >= kind_.size() || kind_[r] != INPUT || !std::isfinite(values[k])
                || values[k] < lo_[r] || values[k] > hi_[r]) return false;
        }
        for (std::size_t k = 0; k < nvr; ++k) f_[offset_[vr[k]]] = values[k];
        i_[dirty_] = 1;
        return true;
    }

    // fmi2GetReal / fmi3GetFloat64 of outputs, inputs and states, the outputs brought up to date first.
    bool get(const unsigned int* vr, std::size_t nvr, double* values)
    {
        if (!on_) return false;
        for (std::size_t k = 0; k < nvr; ++k) {
            if (vr[k] >= kind_.size() || kind_[vr[k]] == NONE) return false;
        }
        if (i_[dirty_] != 0) {
            if (outputs_ != nullptr) {
                if (outputs_(0.0, 0.0, f_, i_) != OK) return false;
            } else {
                i_[dirty_] = 0;
            }
        }
        for (std::size_t k = 0; k < nvr; ++k) {
            const double v = f_[offset_[vr[k]]];
            if (!std::isfinite(v)) return false;
            values[k] = v;
        }
        return true;
    }

    // fmi2DoStep / fmi3DoStep of a granted size (h_ NaN: any): true after a step taken; false leaves the frame as
    // it was.
    bool step(double t, double h)
    {
        return on_ && (h == h_ || std::isnan(h_)) && step_(t, h, f_, i_) == OK;
    }

private:
    static long long item(PyObject* t, Py_ssize_t k)
    {
        return PyLong_AsLongLong(PyTuple_GetItem(t, k));
    }

    bool parse(PyObject* g)
    {
        if (!PyTuple_Check(g) || PyTuple_Size(g) != 7) return false;
        f_ = reinterpret_cast<double*>(PyLong_AsVoidPtr(PyTuple_GetItem(g, 0)));
        i_ = reinterpret_cast<int64_t*>(PyLong_AsVoidPtr(PyTuple_GetItem(g, 1)));
        step_ = reinterpret_cast<Entry>(PyLong_AsVoidPtr(PyTuple_GetItem(g, 2)));
        PyObject* out = PyTuple_GetItem(g, 3);
        outputs_ = out == Py_None ? nullptr : reinterpret_cast<Entry>(PyLong_AsVoidPtr(out));
        h_ = PyFloat_AsDouble(PyTuple_GetItem(g, 4));
        dirty_ = item(g, 5);
        PyObject* table = PyTuple_GetItem(g, 6);
        if (PyErr_Occurred() || f_ == nullptr || i_ == nullptr || step_ == nullptr || !PyTuple_Check(table)) {
            return false;
        }
        kind_.clear();
        for (Py_ssize_t k = 0; k < PyTuple_Size(table); ++k) {
            PyObject* row = PyTuple_GetItem(table, k);   // (value reference, kind, offset, lo, hi)
            if (!PyTuple_Check(row) || PyTuple_Size(row) != 5) return false;
            const long long r = item(row, 0);
            if (r < 0 || r > 1000000) return false;
            if (static_cast<std::size_t>(r) >= kind_.size()) {
                kind_.resize(r + 1, NONE);
                offset_.resize(r + 1, 0);
                lo_.resize(r + 1, 0.0);
                hi_.resize(r + 1, 0.0);
            }
            kind_[r] = static_cast<uint8_t>(item(row, 1));
            offset_[r] = item(row, 2);
            lo_[r] = PyFloat_AsDouble(PyTuple_GetItem(row, 3));
            hi_[r] = PyFloat_AsDouble(PyTuple_GetItem(row, 4));
        }
        if (PyErr_Occurred()) return false;
        on_ = true;
        return true;
    }

    bool on_ = false;
    bool never_ = false;
    double* f_ = nullptr;
    int64_t* i_ = nullptr;
    Entry step_ = nullptr;
    Entry outputs_ = nullptr;
    double h_ = 0.0;
    long long dirty_ = 0;
    std::vector<uint8_t> kind_;
    std::vector<long long> offset_;
    std::vector<double> lo_, hi_;
};

} // namespace ehsm
