#include "jamfam/storage/export.hpp"

#include <sstream>

#include "jamfam/base/errors.hpp"
#include "jamfam/network/network_key.hpp"
#include "jamfam/storage/packing.hpp"

namespace jamfam {

namespace {
template <int D>
std::string frame(const nlohmann::json& record) {
  const Configuration<D> c = configuration_from_json<D>(record);
  std::ostringstream os;
  os.precision(17);
  const double L = c.L, g = c.gamma;
  os << c.N() << '\n';
  // a1 = (L,0,0), a2 = (gamma L, L, 0), a3 = (0,0,L); a 2D cell is periodic in x and y only.
  os << "Lattice=\"" << L << " 0 0 " << g * L << ' ' << L << " 0 0 0 " << L << "\" "
     << "Properties=species:S:1:pos:R:3:diameter:R:1 pbc=\"" << (D == 3 ? "T T T" : "T T F")
     << "\" gamma=" << g << " phi=" << record.value("phi", 0.0)
     << " key=" << key_digest(record.value("network_key", std::string())) << '\n';
  for (int k = 0; k < c.N(); ++k)
    os << (c.shat[k] > 1.0 + kRecordTol ? 'L' : 'S') << ' ' << c.x[k][0] << ' ' << c.x[k][1] << ' '
       << (D == 3 ? c.x[k][D - 1] : 0.0) << ' ' << c.a * c.shat[k] << '\n';
  return os.str();
}
}  // namespace

std::string extxyz_frame(const nlohmann::json& record) {
  const int dim = record.value("dim", 2);
  if (dim == 2) return frame<2>(record);
  if (dim == 3) return frame<3>(record);
  throw FormatError("extxyz: dim must be 2 or 3, got " + std::to_string(dim));
}

}  // namespace jamfam
