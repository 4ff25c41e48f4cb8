#include "http/event_hub.h"

#include <algorithm>

namespace cranio::server {

void EventHub::subscribe(const std::string& topic,
                         const std::shared_ptr<WebSocketSession>& session) {
  std::lock_guard lock(mutex_);
  topics_[topic].push_back(session);
}

void EventHub::publish(const std::string& topic, const json& message) {
  auto text = std::make_shared<const std::string>(
      message.dump(-1, ' ', false, json::error_handler_t::replace));
  std::vector<std::shared_ptr<WebSocketSession>> targets;
  {
    std::lock_guard lock(mutex_);
    auto it = topics_.find(topic);
    if (it == topics_.end()) return;
    auto& subs = it->second;
    subs.erase(std::remove_if(subs.begin(), subs.end(),
                              [&](const std::weak_ptr<WebSocketSession>& w) {
                                auto s = w.lock();
                                if (!s || !s->open()) return true;
                                targets.push_back(std::move(s));
                                return false;
                              }),
               subs.end());
  }
  for (auto& s : targets) s->send(text);
}

size_t EventHub::subscriber_count(const std::string& topic) {
  std::lock_guard lock(mutex_);
  auto it = topics_.find(topic);
  if (it == topics_.end()) return 0;
  return static_cast<size_t>(std::count_if(it->second.begin(), it->second.end(), [](const auto& w) {
    auto s = w.lock();
    return s && s->open();
  }));
}

void EventHub::close_all() {
  std::vector<std::shared_ptr<WebSocketSession>> all;
  {
    std::lock_guard lock(mutex_);
    for (auto& [topic, subs] : topics_)
      for (auto& w : subs)
        if (auto s = w.lock()) all.push_back(std::move(s));
    topics_.clear();
  }
  for (auto& s : all) s->close();
}

}  // namespace cranio::server
