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

/// Link counters; all saturate at their maximum instead of wrapping (STATUS reports them as
/// u16, saturating again).
struct LinkCounters {
  uint32_t rx_frames;       ///< frames with a valid CRC
  uint32_t crc_errors;      ///< CRC mismatch (damage, or a peer built from another definition)
  uint32_t framing_errors;  ///< COBS violation (truncated block) or frame shorter than 4 bytes
  uint32_t overruns;        ///< frame longer than the RX buffer (kMaxFrame), or not poll()ed
  uint32_t dropped_tx;      ///< frames not sent because the TX ring had no room for all of it
};

/// Framing layer: incremental COBS decode with CRC check on RX; COBS encode into a TX ring on TX.
///
/// All calls from one context (the main loop); the HAL moves bytes with tx_pop() into its UART
/// (e.g. as much as the UART's own buffer has room for). No heap, never blocks, never sends a
/// partial frame. RX capacity is proto::kMaxFrame; the TX ring is caller-provided static storage
/// (see LinkBuffers). Frames are [msg_id][seq][payload][crc16 LE], COBS-encoded, 0x00-terminated.
class Link {
 public:
  /// @param tx_buf static storage for the TX ring, @p tx_capacity bytes (>= proto::kMaxWireFrame
  ///        to be able to send every message; 192-256 on the Uno).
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

  /// Bytes waiting in the TX ring.
  uint16_t tx_available() const { return tx_used_; }
  /// Free bytes in the TX ring.
  uint16_t tx_free() const { return static_cast<uint16_t>(tx_cap_ - tx_used_); }
  uint16_t tx_capacity() const { return tx_cap_; }
  /// Move up to @p cap queued bytes into @p buf; returns how many.
  uint16_t tx_pop(uint8_t* buf, uint16_t cap);

  /// Next TX sequence number (tests; the core has no need to set it).
  void set_tx_seq(uint8_t seq) { tx_seq_ = seq; }
  uint8_t tx_seq() const { return tx_seq_; }

  const LinkCounters& counters() const { return counters_; }

  /// Wire bytes of a frame with a @p len byte payload (COBS overhead and delimiter included).
  static uint16_t wire_size(uint8_t len) {
    return static_cast<uint16_t>(len + proto::kFrameOverhead + 2u);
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

  // TX ring.
  uint8_t* tx_buf_;
  uint16_t tx_cap_;
  uint16_t tx_head_;  // next write position
  uint16_t tx_tail_;  // next read position
  uint16_t tx_used_;
  uint8_t tx_seq_;

  uint16_t fingerprint_;
  LinkCounters counters_;
};

/// A Link with its TX ring as a member: `static fd::LinkBuffers<256> link;`.
template <uint16_t TxCapacity>
class LinkBuffers : public Link {
 public:
  static_assert(TxCapacity >= proto::kMaxWireFrame, "TX ring smaller than the largest frame");
  explicit LinkBuffers(uint16_t fingerprint = proto::kSchemaFingerprint16)
      : Link(storage_, TxCapacity, fingerprint) {}

 private:
  uint8_t storage_[TxCapacity];
};

}  // namespace fd

#endif  // FD_CORE_LINK_H_
