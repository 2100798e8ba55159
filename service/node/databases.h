// Loading the DBCs a config names (or the built-in ones) and checking that they carry what the
// pipeline needs, once at start-up.
#pragma once

#include <memory>

#include "can/messages/message_catalog.h"
#include "common/expected.h"
#include "dbc/database.h"
#include "service/node/config.h"

namespace rimodo::service {

struct Databases {
  dbc::Database rimodo;
  dbc::Database vehicle;
  messages::Catalog catalog;  // the message schema bound to the two (they never move: held by pointer)
};

struct LoadOptions {
  bool require_dbw = false;  // the controllers' messages too (rimodo control, the simulated DBW car)
};

// The message schema's options from the config (the speedometer's names, the DBCs' names for errors).
messages::CatalogOptions CatalogOptionsFor(const ServiceConfig& config);

// Loads both databases, logs their warnings, and binds the message schema to them (a message or
// signal rimodo uses that is missing is an error naming it).
Expected<std::unique_ptr<Databases>> LoadDatabases(const ServiceConfig& config, const LoadOptions& options = {});

}  // namespace rimodo::service
