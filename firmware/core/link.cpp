// link: COBS/CRC framing of the serial protocol, static buffers, total decoding (docs/protocol.md).
#include "link.h"

namespace fd {

namespace {

void sat_inc(uint32_t* c) {
  if (*c != 0xFFFFFFFFUL) ++*c;
}

}  // namespace

uint16_t crc16_update(uint16_t crc, uint8_t byte) {
  crc = static_cast<uint16_t>(crc ^ static_cast<uint16_t>(static_cast<uint16_t>(byte) << 8));
  for (uint8_t i = 0; i < 8; ++i) {
    if (crc & 0x8000u) {
      crc = static_cast<uint16_t>(static_cast<uint16_t>(crc << 1) ^ 0x1021u);
    } else {
      crc = static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

uint16_t crc16(const uint8_t* data, size_t len, uint16_t crc) {
  for (size_t i = 0; i < len; ++i) crc = crc16_update(crc, data[i]);
  return crc;
}

Link::Link(uint8_t* tx_buf, uint16_t tx_capacity, uint16_t fingerprint)
    : tx_buf_(tx_buf), tx_cap_(tx_capacity), fingerprint_(fingerprint) {
  reset();
}

void Link::reset() {
  rx_restart();
  rx_pending_ = false;
  pending_len_ = 0;
  tx_head_ = 0;
  tx_tail_ = 0;
  tx_used_ = 0;
  tx_seq_ = 0;
  counters_.rx_frames = 0;
  counters_.crc_errors = 0;
  counters_.framing_errors = 0;
  counters_.overruns = 0;
  counters_.dropped_tx = 0;
}

void Link::rx_restart() {
  rx_len_ = 0;
  rx_code_ = 0;
  rx_left_ = 0;
  rx_started_ = false;
  rx_oversize_ = false;
}

bool Link::feed(uint8_t byte, LinkFrame* out) {
  if (rx_pending_) {  // the previous frame was never collected
    rx_pending_ = false;
    sat_inc(&counters_.overruns);
  }
  if (byte != 0) {
    rx_byte(byte);
    return false;
  }
  LinkFrame frame;
  const bool ok = rx_end(&frame);
  if (ok) {
    if (out != nullptr) {
      *out = frame;
    } else {
      rx_pending_ = true;
    }
  }
  // rx_buf_ keeps the frame until the next byte; only the decoder state restarts.
  const uint8_t len = rx_len_;
  rx_restart();
  pending_len_ = len;
  return ok;
}

bool Link::poll(LinkFrame* out) {
  if (!rx_pending_) return false;
  rx_pending_ = false;
  out->msg_id = rx_buf_[0];
  out->seq = rx_buf_[1];
  out->len = static_cast<uint8_t>(pending_len_ - proto::kFrameOverhead);
  out->payload = rx_buf_ + 2;
  return true;
}

void Link::rx_byte(uint8_t b) {
  rx_started_ = true;
  if (rx_oversize_) return;
  uint8_t data;
  if (rx_left_ == 0) {  // b is a COBS code byte: starts a block
    const bool zero_before = rx_code_ != 0 && rx_code_ != 0xFFu;
    rx_code_ = b;
    rx_left_ = static_cast<uint8_t>(b - 1u);
    if (!zero_before) return;
    data = 0;  // the zero the previous block stood for
  } else {
    data = b;
    --rx_left_;
  }
  if (rx_len_ >= proto::kMaxFrame) {
    rx_oversize_ = true;
    return;
  }
  rx_buf_[rx_len_++] = data;
}

bool Link::rx_end(LinkFrame* out) {
  if (!rx_started_) return false;  // back-to-back delimiters: idle line, not an error
  if (rx_oversize_) {
    sat_inc(&counters_.overruns);
    return false;
  }
  if (rx_left_ != 0 || rx_len_ < proto::kFrameOverhead) {
    sat_inc(&counters_.framing_errors);
    return false;
  }
  const uint8_t body = static_cast<uint8_t>(rx_len_ - 2u);
  const uint16_t want = static_cast<uint16_t>(
      static_cast<uint16_t>(rx_buf_[body]) |
      static_cast<uint16_t>(static_cast<uint16_t>(rx_buf_[body + 1u]) << 8));
  const uint16_t got = crc16(rx_buf_, body, proto::crc_seed(rx_buf_[0], fingerprint_));
  if (got != want) {
    sat_inc(&counters_.crc_errors);
    return false;
  }
  sat_inc(&counters_.rx_frames);
  out->msg_id = rx_buf_[0];
  out->seq = rx_buf_[1];
  out->len = static_cast<uint8_t>(rx_len_ - proto::kFrameOverhead);
  out->payload = rx_buf_ + 2;
  return true;
}

void Link::tx_put(uint16_t pos, uint8_t b) { tx_buf_[pos] = b; }

bool Link::send(uint8_t msg_id, const uint8_t* payload, uint8_t len) {
  const uint8_t seq = tx_seq_++;
  if (len > proto::kMaxPayload) {
    sat_inc(&counters_.dropped_tx);
    return false;
  }
  const uint16_t need = wire_size(len);
  if (need > tx_free()) {
    sat_inc(&counters_.dropped_tx);
    return false;
  }
  uint16_t crc = proto::crc_seed(msg_id, fingerprint_);
  crc = crc16_update(crc, msg_id);
  crc = crc16_update(crc, seq);
  crc = crc16(payload, len, crc);
  // COBS encode (frame < 254 bytes: no 0xFF blocks) into the ring; the code byte of each block
  // is written when the block ends. tx_head_ moves only once the frame is complete.
  const uint8_t n = static_cast<uint8_t>(len + proto::kFrameOverhead);
  uint16_t code_pos = tx_head_;
  uint16_t pos = tx_head_;
  uint8_t code = 1;
  pos = static_cast<uint16_t>(pos + 1u == tx_cap_ ? 0u : pos + 1u);
  for (uint8_t i = 0; i < n; ++i) {
    uint8_t b;
    if (i == 0) {
      b = msg_id;
    } else if (i == 1) {
      b = seq;
    } else if (i < n - 2) {
      b = payload[i - 2];
    } else if (i == n - 2) {
      b = static_cast<uint8_t>(crc & 0xFFu);
    } else {
      b = static_cast<uint8_t>(crc >> 8);
    }
    if (b == 0) {
      tx_put(code_pos, code);
      code_pos = pos;
      code = 1;
    } else {
      tx_put(pos, b);
      ++code;
    }
    pos = static_cast<uint16_t>(pos + 1u == tx_cap_ ? 0u : pos + 1u);
  }
  tx_put(code_pos, code);
  tx_put(pos, 0);
  pos = static_cast<uint16_t>(pos + 1u == tx_cap_ ? 0u : pos + 1u);
  tx_head_ = pos;
  tx_used_ = static_cast<uint16_t>(tx_used_ + need);
  return true;
}

uint16_t Link::tx_pop(uint8_t* buf, uint16_t cap) {
  uint16_t n = 0;
  while (n < cap && tx_used_ > 0) {
    buf[n++] = tx_buf_[tx_tail_];
    tx_tail_ = static_cast<uint16_t>(tx_tail_ + 1u == tx_cap_ ? 0u : tx_tail_ + 1u);
    --tx_used_;
  }
  return n;
}

}  // namespace fd
