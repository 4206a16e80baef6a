#pragma once
// granum's static solvers (SPEC §4) in one include: the energy landscape and its Hessian, the
// minimisers (gradient descent, nonlinear CG, trust-region Newton–Steihaug, FIRE and FIRE 2.0,
// L-BFGS when LBFGSpp is available), the minimize() driver, the run-time solver choice, the
// athermal quasi-static driver aqs() and the elastic moduli from the Hessian.

#include "granum/concepts/minimizer.hpp"
#include "granum/concepts/system.hpp"
#include "granum/minimize/aqs.hpp"
#include "granum/minimize/convergence.hpp"
#include "granum/minimize/driver.hpp"
#include "granum/minimize/elastic_moduli.hpp"
#include "granum/minimize/fire.hpp"
#include "granum/minimize/gradient_descent.hpp"
#include "granum/minimize/hessian.hpp"
#include "granum/minimize/hybrid.hpp"
#include "granum/minimize/landscape.hpp"
#include "granum/minimize/lbfgs.hpp"
#include "granum/minimize/nonlinear_cg.hpp"
#include "granum/minimize/preconditioner.hpp"
#include "granum/minimize/solver.hpp"
#include "granum/minimize/trust_region.hpp"
