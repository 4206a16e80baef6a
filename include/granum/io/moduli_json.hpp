#pragma once
// moduli.json: the elastic moduli of minimize::elastic_moduli as a JSON document, with their
// convention and units (the fit reads bulk_modulus_B and shear_modulus_G from it).

#include "granum/io/json.hpp"
#include "granum/minimize/elastic_moduli.hpp"

namespace granum::io {

template <int D>
json moduli_json(const minimize::elastic_moduli_result<D>& m) {
  json j;
  j["bulk_modulus_B"] = m.bulk_modulus_B;
  j["shear_modulus_G"] = m.shear_modulus_G;
  j["affine_bulk_modulus_B"] = m.affine_bulk_modulus_B;
  j["affine_shear_modulus_G"] = m.affine_shear_modulus_G;
  j["dtau_dvolumetric"] = m.dtau_dvolumetric;
  j["dpressure_dshear"] = m.dpressure_dshear;
  j["pressure"] = m.pressure;
  j["deviatoric_stress"] = m.deviatoric_stress;
  j["contacts"] = m.contacts;
  j["linear_solves_converged"] = m.converged;
  j["convention"] =
      "B = (1/2) dp/d(eps_v), G = (1/2) dtau/dgamma; p = tr(sigma)/D, tau = (sigma_yy - "
      "sigma_xx)/2, eps_v = tr(eps), gamma = eps_yy - eps_xx, compression positive, logarithmic "
      "strains";
  j["units"] = D == 2 ? "N/m" : "N/m^2";
  return j;
}

}  // namespace granum::io
