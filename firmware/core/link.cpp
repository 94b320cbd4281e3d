// link: COBS/CRC framing of the serial protocol, static buffers, total decoding (docs/protocol.md).
#include "link.h"

namespace fd {

namespace {

void sat_inc(uint32_t* c) {
  if (*c != 0xFFFFFFFFUL) ++*c;
}

void sat_inc(uint16_t* c) {
  if (*c != 0xFFFFU) ++*c;
}

}  // namespace

// Byte-at-a-time form of the bitwise poly-0x1021 update (the well-known XMODEM identity):
// with x = (crc >> 8) ^ byte, x ^= x >> 4, the eight shift/xor steps collapse to
// crc' = (crc << 8) ^ (x << 12) ^ (x << 5) ^ x. Equal to the bitwise loop for every (crc, byte)
// (tests/protocol checks it against binascii.crc_hqx); no table, ~25 cycles a byte on the AVR
// instead of ~115.
__attribute__((always_inline)) static inline uint16_t crc16_step(uint16_t crc, uint8_t byte) {
  uint8_t x = static_cast<uint8_t>(static_cast<uint8_t>(crc >> 8) ^ byte);
  x = static_cast<uint8_t>(x ^ static_cast<uint8_t>(x >> 4));
  const uint8_t lo = static_cast<uint8_t>(crc);
  // (x << 12) ^ (x << 5) ^ x, assembled per byte: high = lo ^ (x << 4) ^ (x >> 3),
  // low = (x << 5) ^ x (8-bit operations only).
  const uint8_t hi = static_cast<uint8_t>(lo ^ static_cast<uint8_t>(x << 4) ^ static_cast<uint8_t>(x >> 3));
  const uint8_t lo2 = static_cast<uint8_t>(static_cast<uint8_t>(x << 5) ^ x);
  return static_cast<uint16_t>(static_cast<uint16_t>(hi) << 8 | lo2);
}

uint16_t crc16_update(uint16_t crc, uint8_t byte) { return crc16_step(crc, byte); }

uint16_t crc16(const uint8_t* data, size_t len, uint16_t crc) {
  for (size_t i = 0; i < len; ++i) crc = crc16_step(crc, data[i]);
  return crc;
}

Link::Link(uint8_t* tx_buf, uint16_t tx_capacity, uint16_t fingerprint)
    : tx_buf_(tx_buf),
      tx_cap_(tx_capacity < kMaxTxCapacity ? tx_capacity : kMaxTxCapacity),
      fingerprint_(fingerprint) {
  reset();
}

void Link::reset() {
  rx_restart();
  rx_pending_ = false;
  pending_len_ = 0;
  // Only before a consumer in another context starts (the Uno's UART ISR is enabled after
  // app_init): both sides' positions and counts are written here.
  tx_head_ = 0;
  tx_wr_ = 0;
  tx_tail_ = 0;
  tx_rd_ = 0;
  tx_seq_ = 0;
  counters_ = LinkCounters();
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


bool Link::send(uint8_t msg_id, const uint8_t* payload, uint8_t len) {
  const uint8_t seq = tx_seq_++;
  const uint16_t need = wire_size(len);
  if (len > proto::kMaxPayload || need > tx_free()) {
    sat_inc(&counters_.dropped_tx);
    return false;
  }
  // The frame before COBS: [msg_id][seq][payload][crc16 LE], the CRC over the bytes before it.
  uint8_t frame[proto::kMaxFrame];
  frame[0] = msg_id;
  frame[1] = seq;
  for (uint8_t i = 0; i < len; ++i) frame[2 + i] = payload[i];
  const uint8_t body = static_cast<uint8_t>(len + 2u);
  const uint16_t crc = crc16(frame, body, proto::crc_seed(msg_id, fingerprint_));
  frame[body] = static_cast<uint8_t>(crc & 0xFFu);
  frame[body + 1u] = static_cast<uint8_t>(crc >> 8);
  // COBS encode (frame < 254 bytes: no 0xFF blocks) into the ring: a zero byte closes the block,
  // writing the block's code byte where the block began. The ring position wraps by a compare
  // (no division; at most kMaxTxCapacity = 255 bytes, so 8-bit positions). tx_head_ moves only
  // once the frame is complete.
  uint8_t* const buf = tx_buf_;
  const uint8_t cap = static_cast<uint8_t>(tx_cap_);
  uint8_t code_pos = tx_head_;
  uint8_t pos = tx_head_;
  uint8_t code = 1;
  if (++pos == cap) pos = 0;
  const uint8_t* const end = frame + body + 2u;
  for (const uint8_t* p = frame; p != end; ++p) {
    const uint8_t b = *p;
    if (b == 0) {
      buf[code_pos] = code;
      code_pos = pos;
      code = 1;
    } else {
      buf[pos] = b;
      ++code;
    }
    if (++pos == cap) pos = 0;
  }
  buf[code_pos] = code;
  buf[pos] = 0;  // the delimiter
  if (++pos == cap) pos = 0;
  tx_head_ = pos;
  // Publish the frame: every byte of it is in the ring before the count moves (a consumer in
  // another context reads only below tx_wr_).
  __atomic_signal_fence(__ATOMIC_SEQ_CST);
  tx_wr_ = static_cast<uint8_t>(tx_wr_ + need);
  return true;
}

// n bytes from s to d. On the AVR ld/st/sbiw/brne on X, Z and a 16-bit count, 8 cycles a byte
// (gcc 5.4 makes 11-14 of the C loop once it is inlined into pump_tx); the simavr tests pop
// every frame through it.
__attribute__((always_inline)) static inline uint8_t* copy_bytes(uint8_t* d, const uint8_t* s,
                                                                 uint16_t n) {
  for (; n != 0; --n) *d++ = *s++;
  return d;
}

uint16_t Link::tx_pop(uint8_t* buf, uint16_t cap) {
  const uint8_t rd = tx_rd_;
  const uint16_t used = static_cast<uint8_t>(tx_wr_ - rd);
  const uint16_t n = cap < used ? cap : used;
  // At most two contiguous runs (the ring wraps once); no per-byte wrap test.
  uint16_t tail = tx_tail_;
  uint16_t first = static_cast<uint16_t>(tx_cap_ - tail);
  if (first > n) first = n;
  buf = copy_bytes(buf, tx_buf_ + tail, first);
  tail = static_cast<uint16_t>(tail + first);
  if (tail == tx_cap_) tail = 0;
  const uint16_t rest = static_cast<uint16_t>(n - first);
  copy_bytes(buf, tx_buf_ + tail, rest);
  tx_tail_ = static_cast<uint8_t>(tail + rest);
  __atomic_signal_fence(__ATOMIC_SEQ_CST);  // the bytes are copied before the slots are freed
  tx_rd_ = static_cast<uint8_t>(rd + n);
  return n;
}

}  // namespace fd
