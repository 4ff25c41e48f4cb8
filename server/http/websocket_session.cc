#include "http/websocket_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include "log.h"

namespace cranio::server {

namespace net = boost::asio;

namespace {

template <typename Stream>
class BasicWebSocketSession final : public WebSocketSession {
 public:
  BasicWebSocketSession(Stream&& stream, size_t max_queue_messages)
      : ws_(std::move(stream)), max_queue_(max_queue_messages) {}

  void accept(Request req) override;
  void start_reading() override;
  void send(std::shared_ptr<const std::string> text, bool droppable) override;
  void close(websocket::close_code code) override;
  void on_text(TextHandler handler) override;
  void on_close(CloseHandler handler) override;

 private:
  std::shared_ptr<BasicWebSocketSession> shared() {
    return std::static_pointer_cast<BasicWebSocketSession>(shared_from_this());
  }
  void do_read();
  void do_write();
  void finish();

  websocket::stream<Stream> ws_;
  beast::flat_buffer buffer_;
  struct Queued {
    std::shared_ptr<const std::string> text;
    bool droppable;
  };
  std::deque<Queued> queue_;  // touched on the strand only
  size_t max_queue_;
  bool writing_ = false;
  bool accepted_ = false;
  bool close_requested_ = false;
  bool read_wanted_ = false, reading_ = false;
  TextHandler on_text_;
  CloseHandler on_close_;
};

template <typename Stream>
void BasicWebSocketSession<Stream>::accept(Request req) {
  beast::get_lowest_layer(ws_).expires_never();
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(http::field::server, "craniod"); }));
  ws_.read_message_max(64 * 1024);
  auto req_ptr = std::make_shared<Request>(std::move(req));
  ws_.async_accept(*req_ptr, [self = shared(), req_ptr](beast::error_code ec) {
    if (ec) {
      log::warn("ws.accept_failed", {{"reason", ec.message()}});
      self->finish();
      return;
    }
    self->accepted_ = true;
    if (self->read_wanted_ && !self->reading_) self->do_read();
    // do_write closes once the queue is empty if a close was asked for meanwhile.
    if (!self->writing_ && (!self->queue_.empty() || self->close_requested_)) self->do_write();
  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::start_reading() {
  net::post(ws_.get_executor(), [self = shared()] {
    self->read_wanted_ = true;
    if (self->accepted_ && self->open_.load() && !self->reading_) self->do_read();
  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::on_text(TextHandler handler) {
  net::post(ws_.get_executor(),
            [self = shared(), h = std::move(handler)]() mutable { self->on_text_ = std::move(h); });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::on_close(CloseHandler handler) {
  net::post(ws_.get_executor(), [self = shared(), h = std::move(handler)]() mutable {
    if (!self->open_.load()) return h();  // closed before the route got here
    self->on_close_ = std::move(h);
  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::send(std::shared_ptr<const std::string> text, bool droppable) {
  if (!open_.load()) return;
  net::post(ws_.get_executor(), [self = shared(), text = std::move(text), droppable]() mutable {
    if (!self->open_.load()) return;
    if (self->queue_.size() >= self->max_queue_) {
      // Keep the newest: live views care about now, not about a backlog. The
      // message being written, if any, is queue_.front() and must stay.
      auto it = self->writing_ ? std::next(self->queue_.begin()) : self->queue_.begin();
      while (it != self->queue_.end() && !it->droppable) ++it;
      if (it != self->queue_.end()) {
        self->queue_.erase(it);
        self->dropped_.fetch_add(1);
      }
    }
    self->queue_.push_back({std::move(text), droppable});
    if (self->accepted_ && !self->writing_) self->do_write();
  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::close(websocket::close_code code) {
  net::post(ws_.get_executor(), [self = shared(), code] {
    if (!self->open_.load() || self->close_requested_) return;
    self->close_requested_ = true;
    if (!self->accepted_) return;  // the accept handler sends what is queued, then closes
    if (!self->writing_) {
      self->ws_.async_close(code, [self](beast::error_code) { self->finish(); });
    }
    // else: do_write notices close_requested_ once the queue drains.
  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::do_read() {
  reading_ = true;
  ws_.async_read(buffer_, [self = shared()](beast::error_code ec, size_t) {
    if (ec) {
      self->finish();
      return;
    }
    std::string text = beast::buffers_to_string(self->buffer_.data());
    self->buffer_.consume(self->buffer_.size());
    if (self->on_text_) {
      try {
        self->on_text_(text);
      } catch (const std::exception& e) {
        log::warn("ws.handler_error", {{"reason", e.what()}});
      }
    }
    self->do_read();
  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::do_write() {
  if (queue_.empty()) {
    if (close_requested_)
      ws_.async_close(websocket::close_code::going_away,
                      [self = shared()](beast::error_code) { self->finish(); });
    return;
  }
  writing_ = true;
  ws_.text(true);
  ws_.async_write(net::buffer(*queue_.front().text),
                  [self = shared()](beast::error_code ec, size_t) {
                    self->writing_ = false;
                    if (ec) {
                      self->finish();
                      return;
                    }
                    self->queue_.pop_front();
                    self->do_write();
                  });
}

template <typename Stream>
void BasicWebSocketSession<Stream>::finish() {
  if (!open_.exchange(false)) return;
  queue_.clear();
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().close(ignored);
  if (on_close_) on_close_();
  token_.reset();
}

}  // namespace

std::shared_ptr<WebSocketSession> make_websocket_session(beast::tcp_stream&& stream,
                                                         size_t max_queue_messages) {
  return std::make_shared<BasicWebSocketSession<beast::tcp_stream>>(std::move(stream),
                                                                    max_queue_messages);
}

std::shared_ptr<WebSocketSession> make_websocket_session(
    beast::ssl_stream<beast::tcp_stream>&& stream, size_t max_queue_messages) {
  return std::make_shared<BasicWebSocketSession<beast::ssl_stream<beast::tcp_stream>>>(
      std::move(stream), max_queue_messages);
}

}  // namespace cranio::server
