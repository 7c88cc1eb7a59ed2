// Export formats for stored packing records (`jamfam export`).
#pragma once
#include <nlohmann/json.hpp>
#include <string>

namespace jamfam {

// One extended-XYZ frame (OVITO, ASE): N, then a comment line with
//   Lattice="L 0 0 gamma*L L 0 0 0 L" Properties=species:S:1:pos:R:3:diameter:R:1 pbc="T T F"
// plus gamma, phi and the key digest; then one line "S|L x y z d" per particle. 2D records
// get z = 0 and pbc="T T F"; 3D records (dim 3) their z and pbc="T T T". Throws FormatError for a bad record.
std::string extxyz_frame(const nlohmann::json& record);

}  // namespace jamfam
