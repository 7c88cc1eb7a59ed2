#include "jamfam/export.hpp"

#include <sstream>

#include "jamfam/errors.hpp"
#include "jamfam/network_key.hpp"
#include "jamfam/packing.hpp"

namespace jamfam {

std::string extxyz_frame(const nlohmann::json& record) {
  const Configuration<2> c = configuration_from_json<2>(record);
  std::ostringstream os;
  os.precision(17);
  const double L = c.L, g = c.gamma;
  os << c.N() << '\n';
  os << "Lattice=\"" << L << " 0 0 " << g * L << ' ' << L << " 0 0 0 " << L << "\" "
     << "Properties=species:S:1:pos:R:3:diameter:R:1 pbc=\"T T F\" gamma=" << g
     << " phi=" << record.value("phi", 0.0)
     << " key=" << key_digest(record.value("network_key", std::string())) << '\n';
  for (int k = 0; k < c.N(); ++k)
    os << (c.shat[k] > 1.0 + 1e-12 ? 'L' : 'S') << ' ' << c.x[k][0] << ' ' << c.x[k][1] << " 0 "
       << c.a * c.shat[k] << '\n';
  return os.str();
}

}  // namespace jamfam
