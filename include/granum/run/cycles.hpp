#pragma once
// The drivers of cyclic protocols, dynamics and quasi-static, with their observers and their
// progress value: run_cycles(dynamics{...}, ...) and run_cycles(quasi_static{...}, ...).

#include "granum/run/dynamics.hpp"
#include "granum/run/observers.hpp"
#include "granum/run/output.hpp"
#include "granum/run/protocol.hpp"
#include "granum/run/quasi_static.hpp"
#include "granum/run/state.hpp"
