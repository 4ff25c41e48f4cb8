// Replays an ended session's recording over its live WebSocket (…/live?replay=1): the same
// messages as live — snapshot, frames, events at their times, end — paced on the wall clock at
// `speed` × real time and at most rate_hz frames per second. Beliefs were not recorded; a
// replayed frame carries the recorded ABF state (and a one-hot belief of it).
#pragma once

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>

#include "http/websocket_session.h"

namespace cranio::session {

// Starts a thread of its own; returns false (and sends nothing) when too many replays run.
bool start_replay(const std::shared_ptr<server::WebSocketSession>& ws, nlohmann::json session,
                  std::filesystem::path recording, double rate_hz, double speed);

}  // namespace cranio::session
