// link: COBS/CRC framing of the serial protocol, static buffers, total decoding (docs/protocol.md).
#ifndef FD_CORE_LINK_H_
#define FD_CORE_LINK_H_

#include <stddef.h>
#include <stdint.h>

#include "../generated/protocol.h"

namespace fd {

/// CRC-16/CCITT, poly 0x1021, non-reflected (Python's binascii.crc_hqx), one byte.
/// Bitwise: no 512-byte table in the Uno's SRAM. Not avr-libc's _crc_ccitt_update (reflected).
uint16_t crc16_update(uint16_t crc, uint8_t byte);

/// CRC-16 of `len` bytes starting from `crc`.
uint16_t crc16(const uint8_t* data, size_t len, uint16_t crc);

/// A received frame with a valid CRC. `payload` points into the link's RX buffer and stays
/// valid until the next feed().
struct LinkFrame {
  uint8_t msg_id;
  uint8_t seq;
  uint8_t len;             ///< payload length [bytes]
  const uint8_t* payload;  ///< `len` bytes, little-endian fields
};

/// Link counters; all saturate at their maximum instead of wrapping. The error counters are
/// 16 bits, the width STATUS reports them in (2 B of RAM each instead of 4); rx_frames is 32,
/// as STATUS's field.
struct LinkCounters {
  uint32_t rx_frames;       ///< frames with a valid CRC
  uint16_t crc_errors;      ///< CRC mismatch (damage, or a peer built from another definition)
  uint16_t framing_errors;  ///< COBS violation (truncated block) or frame shorter than 4 bytes
  uint16_t overruns;        ///< frame longer than the RX buffer (kMaxFrame), or not poll()ed
  uint16_t dropped_tx;      ///< frames not sent because the TX ring had no room for all of it
};

/// Framing layer: incremental COBS decode with CRC check on RX; COBS encode into a TX ring on TX.
///
/// All calls from one context (the main loop), except that the TX ring may be drained from
/// another one (the UART's data-register-empty ISR on the Uno: tx_pop_byte()) while the main
/// loop sends. The ring is single-producer, single-consumer: send() writes the bytes, then
/// publishes them by advancing its own byte count tx_wr_; the consumer (tx_pop / tx_pop_byte)
/// reads a byte before advancing its own count tx_rd_. Each side writes only its own position and
/// count, the counts are 8 bits (one AVR store), and used = tx_wr_ - tx_rd_ mod 256 (the
/// capacity is at most 255), so neither side disables interrupts. The consumer only ever sees
/// whole frames. No heap, never blocks, never sends a partial frame. RX capacity is
/// proto::kMaxFrame; the TX ring is caller-provided static storage (see LinkBuffers). Frames are
/// [msg_id][seq][payload][crc16 LE], COBS-encoded, 0x00-terminated.
class Link {
 public:
  /// @param tx_buf static storage for the TX ring, @p tx_capacity bytes (>= proto::kMaxWireFrame
  ///        to be able to send every message; 128 on the Uno; at most kMaxTxCapacity, larger
  ///        values are clamped to it).
  /// @param fingerprint CRC seed of non-frozen messages (tests use another to emulate a peer
  ///        built from a different definition).
  Link(uint8_t* tx_buf, uint16_t tx_capacity,
       uint16_t fingerprint = proto::kSchemaFingerprint16);

  /// Forget partial RX state, empty the TX ring, zero counters and the TX sequence number.
  void reset();

  // ---- receive ----

  /// Feed one received byte. Returns true when it completed a valid frame, which is then
  /// available through poll() (or @p out if given) until the next feed(). A frame not
  /// collected with poll() before the next feed() is dropped (counted as an overrun).
  bool feed(uint8_t byte, LinkFrame* out = nullptr);

  /// Take the frame completed by the last feed(); false if there is none.
  bool poll(LinkFrame* out);

  // ---- transmit ----

  /// Frame and queue a message with the link's TX sequence number (incremented for every
  /// attempt, so a dropped frame shows as a gap in seq). Returns false, counting dropped_tx,
  /// when the whole frame does not fit in the TX ring or @p len exceeds proto::kMaxPayload.
  bool send(uint8_t msg_id, const uint8_t* payload, uint8_t len);

  /// Send a generated message struct: its packed bytes are the payload (protocol.h), so they
  /// go to send() as they are, with no intermediate encode copy.
  template <class T>
  bool send_msg(const T& msg) {
    return send(T::kId, proto::detail::bytes_of(msg), T::kSize);
  }

  /// The largest TX ring: the byte counts are 8 bits.
  static constexpr uint16_t kMaxTxCapacity = 255;

  /// Bytes waiting in the TX ring.
  uint16_t tx_available() const { return static_cast<uint8_t>(tx_wr_ - tx_rd_); }
  /// Free bytes in the TX ring.
  uint16_t tx_free() const { return static_cast<uint16_t>(tx_cap_ - tx_available()); }
  uint16_t tx_capacity() const { return tx_cap_; }
  /// Move up to @p cap queued bytes into @p buf; returns how many (the consumer side).
  uint16_t tx_pop(uint8_t* buf, uint16_t cap);

  /// Next TX sequence number (tests; the core has no need to set it).
  void set_tx_seq(uint8_t seq) { tx_seq_ = seq; }
  uint8_t tx_seq() const { return tx_seq_; }

  const LinkCounters& counters() const { return counters_; }

  /// Wire bytes of a frame with a @p len byte payload (COBS overhead and delimiter included).
  static uint16_t wire_size(uint8_t len) {
    return static_cast<uint16_t>(len + proto::kFrameOverhead + 2u);
  }

 protected:
  // One queued byte from the ring at buf (tx_buf_) of cap (tx_cap_) bytes, for a consumer in
  // another context; false when the ring is empty. LinkBuffers passes its own storage and size,
  // link-time constants, so an ISR loads no pointer.
  __attribute__((always_inline)) bool pop_byte(const uint8_t* buf, uint8_t cap, uint8_t* out) {
    const uint8_t rd = tx_rd_;
    if (rd == tx_wr_) return false;
    uint8_t t = tx_tail_;
    *out = buf[t];
    if (++t == cap) t = 0;
    tx_tail_ = t;
    tx_rd_ = static_cast<uint8_t>(rd + 1u);  // after the read: the producer may reuse the slot
    return true;
  }

 private:
  void rx_restart();
  void rx_byte(uint8_t b);
  bool rx_end(LinkFrame* out);

  // RX state: COBS decode straight into rx_buf_.
  uint8_t rx_buf_[proto::kMaxFrame];
  uint8_t rx_len_;     // decoded bytes so far
  uint8_t rx_code_;    // code byte of the current block
  uint8_t rx_left_;    // data bytes still expected in the current block
  bool rx_started_;    // at least one byte since the last delimiter
  bool rx_oversize_;   // overrun: discard until the next delimiter
  bool rx_pending_;    // a valid frame waits for poll()
  uint8_t pending_len_;  // its decoded length

  // TX ring (see the class comment for who writes what).
  uint8_t* tx_buf_;
  uint16_t tx_cap_;             // <= kMaxTxCapacity
  uint8_t tx_head_;             // next write position (producer)
  volatile uint8_t tx_wr_;      // bytes written, mod 256 (producer)
  uint8_t tx_tail_;             // next read position (consumer)
  volatile uint8_t tx_rd_;      // bytes read, mod 256 (consumer)
  uint8_t tx_seq_;

  uint16_t fingerprint_;
  LinkCounters counters_;
};

/// A Link with its TX ring as a member: `static fd::LinkBuffers<128> link;`.
template <uint16_t TxCapacity>
class LinkBuffers : public Link {
 public:
  static_assert(TxCapacity >= proto::kMaxWireFrame, "TX ring smaller than the largest frame");
  static_assert(TxCapacity <= Link::kMaxTxCapacity, "TX ring larger than 8-bit counts allow");
  explicit LinkBuffers(uint16_t fingerprint = proto::kSchemaFingerprint16)
      : Link(storage_, TxCapacity, fingerprint) {}

  /// One queued byte, for a consumer in another context (the Uno's UART ISR): false when
  /// the ring is empty. May run while the main loop is inside send().
  __attribute__((always_inline)) bool tx_pop_byte(uint8_t* out) {
    return pop_byte(storage_, static_cast<uint8_t>(TxCapacity), out);
  }

 private:
  uint8_t storage_[TxCapacity];
};

}  // namespace fd

#endif  // FD_CORE_LINK_H_
