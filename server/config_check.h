// `craniod --check-config`: what an installer or a service manager asks before (re)starting
// craniod — is this configuration usable here? Parsing and ranges are checked by parse_args;
// this looks at the machine: folders, files, addresses.
#pragma once

#include <string>
#include <vector>

#include "config.h"

namespace cranio::server {

struct ConfigCheck {
  std::vector<std::string> problems;  // each names the setting and what is wrong with it
  std::vector<std::string> notes;     // what was found (plugin counts, the data folder)
};

// Never throws for a problem it finds; reads only (creates nothing).
ConfigCheck check_config(const Config& config);

}  // namespace cranio::server
