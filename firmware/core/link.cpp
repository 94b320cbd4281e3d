// link: COBS/CRC framing of the serial protocol, static buffers, total decoding (docs/protocol.md).
#include "link.h"

namespace fd {

namespace {

void sat_inc(uint32_t* c) {
  if (*c != 0xFFFFFFFFUL) ++*c;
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
  crc = crc16_step(crc, msg_id);
  crc = crc16_step(crc, seq);
  // COBS encode (frame < 254 bytes: no 0xFF blocks) into the ring; the code byte of each block
  // is written when the block ends. tx_head_ moves only once the frame is complete. The ring
  // position wraps by a compare (no division); the payload loop also folds the CRC in.
  uint8_t* const buf = tx_buf_;
  const uint16_t cap = tx_cap_;
  uint16_t code_pos = tx_head_;
  uint16_t pos = tx_head_;
  uint8_t code = 1;
  if (++pos == cap) pos = 0;
  const uint8_t head[2] = {msg_id, seq};
  for (uint8_t i = 0; i < 2; ++i) {
    const uint8_t b = head[i];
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
#if defined(__AVR__) && defined(__OPTIMIZE__)  // (-O0 has too few free registers for it)
  // The payload loop in assembly (gcc 5.4 makes ~48 cycles a byte of the C form below, this is
  // ~38): the same CRC step (the shift/xor form of crc16_step) and COBS bookkeeping on pointers;
  // a zero byte closes the block through Z (saved on the stack). Every frame the firmware sends
  // is CRC-checked and COBS-decoded by the Python codec in the simavr tests.
  if (len != 0) {
    const uint8_t* src = payload;
    uint8_t* p = buf + pos;
    uint8_t* cp = buf + code_pos;
    uint8_t* const end = buf + cap;
    uint8_t n = len;
    uint8_t b;
    uint8_t t;
    __asm__ volatile(
        "1:\n\t"
        "ld   %[b], Z+\n\t"
        "eor  %B[crc], %[b]\n\t"  // x = hi ^ b
        "mov  %[t], %B[crc]\n\t"
        "swap %[t]\n\t"
        "andi %[t], 0x0F\n\t"
        "eor  %B[crc], %[t]\n\t"  // x ^= x >> 4
        "mov  %[t], %B[crc]\n\t"
        "swap %[t]\n\t"
        "andi %[t], 0xF0\n\t"
        "eor  %A[crc], %[t]\n\t"  // lo ^= x << 4
        "mov  %[t], %B[crc]\n\t"
        "lsr  %[t]\n\t"
        "lsr  %[t]\n\t"
        "lsr  %[t]\n\t"
        "eor  %A[crc], %[t]\n\t"  // lo ^= x >> 3: the new high byte
        "mov  %[t], %B[crc]\n\t"
        "swap %[t]\n\t"
        "lsl  %[t]\n\t"
        "andi %[t], 0xE0\n\t"
        "eor  %[t], %B[crc]\n\t"  // (x << 5) ^ x: the new low byte
        "mov  %B[crc], %A[crc]\n\t"
        "mov  %A[crc], %[t]\n\t"
        "tst  %[b]\n\t"
        "brne 2f\n\t"
        "push r30\n\t"  // a zero ends the block: its code byte goes to *cp
        "push r31\n\t"
        "movw r30, %[cp]\n\t"
        "st   Z, %[code]\n\t"
        "pop  r31\n\t"
        "pop  r30\n\t"
        "movw %[cp], r26\n\t"
        "clr  %[code]\n\t"
        "inc  %[code]\n\t"
        "rjmp 3f\n\t"
        "2:\n\t"
        "st   X, %[b]\n\t"
        "inc  %[code]\n\t"
        "3:\n\t"
        "adiw r26, 1\n\t"  // ring wrap by a compare
        "cp   r26, %A[end]\n\t"
        "cpc  r27, %B[end]\n\t"
        "brne 4f\n\t"
        "movw r26, %[start]\n\t"
        "4:\n\t"
        "dec  %[n]\n\t"
        "brne 1b\n\t"
        : [src] "+z"(src), [p] "+x"(p), [cp] "+r"(cp), [crc] "+r"(crc), [code] "+r"(code),
          [n] "+r"(n), [b] "=&r"(b), [t] "=&d"(t)
        : [start] "r"(buf), [end] "r"(end)
        : "memory");
    pos = static_cast<uint16_t>(p - buf);
    code_pos = static_cast<uint16_t>(cp - buf);
  }
#else
  for (uint8_t i = 0; i < len; ++i) {
    const uint8_t b = payload[i];
    crc = crc16_step(crc, b);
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
#endif
  const uint8_t tail[2] = {static_cast<uint8_t>(crc & 0xFFu), static_cast<uint8_t>(crc >> 8)};
  for (uint8_t i = 0; i < 2; ++i) {
    const uint8_t b = tail[i];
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
  buf[pos] = 0;
  if (++pos == cap) pos = 0;
  tx_head_ = pos;
  tx_used_ = static_cast<uint16_t>(tx_used_ + need);
  return true;
}

uint16_t Link::tx_pop(uint8_t* buf, uint16_t cap) {
  const uint16_t n = cap < tx_used_ ? cap : tx_used_;
  // At most two contiguous runs (the ring wraps once); pointer loops, no per-byte wrap test.
  uint16_t tail = tx_tail_;
  uint16_t first = static_cast<uint16_t>(tx_cap_ - tail);
  if (first > n) first = n;
  const uint8_t* src = tx_buf_ + tail;
  for (uint16_t i = first; i != 0; --i) *buf++ = *src++;
  tail = static_cast<uint16_t>(tail + first);
  if (tail == tx_cap_) tail = 0;
  const uint16_t rest = static_cast<uint16_t>(n - first);
  src = tx_buf_ + tail;
  for (uint16_t i = rest; i != 0; --i) *buf++ = *src++;
  tail = static_cast<uint16_t>(tail + rest);
  tx_tail_ = tail;
  tx_used_ = static_cast<uint16_t>(tx_used_ - n);
  return n;
}

}  // namespace fd
