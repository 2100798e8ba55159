// Loading the DBCs a config names (or the built-in ones) and checking that they carry what the
// pipeline needs, once at start-up.
#pragma once

#include <memory>

#include "common/expected.h"
#include "dbc/database.h"
#include "service/node/config.h"

namespace rimodo::service {

struct Databases {
  dbc::Database rimodo;
  dbc::Database vehicle;
};

// Loads both databases, logs their warnings, and checks the messages and signals rimodo uses.
Expected<std::unique_ptr<Databases>> LoadDatabases(const ServiceConfig& config);

}  // namespace rimodo::service
