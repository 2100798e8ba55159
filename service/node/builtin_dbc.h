// The project's DBC files, built into the binary (used when the config names no file).
#pragma once

#include <string_view>

namespace rimodo::service {
std::string_view BuiltinRimodoDbc();   // dbc/rimodo.dbc
std::string_view BuiltinVehicleDbc();  // dbc/vehicles/e2o_dbw.dbc
}  // namespace rimodo::service
