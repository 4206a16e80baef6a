#pragma once
// granum: discrete particle simulation of granular materials (header-only, C++20).
// This umbrella header pulls in the library without Boost; the constitutive-model companion
// (granum/model/odeint.hpp) is its own target, granum::odeint.

#include "granum/boundary/periodic_box.hpp"
#include "granum/boundary/protocols.hpp"
#include "granum/concepts/boundary.hpp"
#include "granum/concepts/contact_law.hpp"
#include "granum/concepts/stepper.hpp"
#include "granum/concepts/system.hpp"
#include "granum/contact/collision.hpp"
#include "granum/contact/hertz.hpp"
#include "granum/contact/linear_spring_dashpot.hpp"
#include "granum/contact/undamped.hpp"
#include "granum/core/error.hpp"
#include "granum/core/particles.hpp"
#include "granum/core/run_result.hpp"
#include "granum/core/vector.hpp"
#include "granum/damping/background_friction.hpp"
#include "granum/integrate/integrate.hpp"
#include "granum/integrate/resume.hpp"
#include "granum/integrate/time_step.hpp"
#include "granum/integrate/velocity_verlet.hpp"
#include "granum/neighbor/all_pairs.hpp"
#include "granum/neighbor/verlet_list.hpp"
#include "granum/observe/measures.hpp"
#include "granum/particle_system.hpp"
#include "granum/version.hpp"
