// proto_abi: extern "C" entry points of the protocol layer for host tests (loaded with ctypes).
#include <stddef.h>
#include <stdint.h>

#include "../core/link.h"

extern "C" {

/// Counters of one fuzz/feed run (all uint32 for ctypes).
struct fd_proto_counters {
  uint32_t rx_frames;       ///< frames with a valid CRC (link)
  uint32_t crc_errors;      ///< link
  uint32_t framing_errors;  ///< link
  uint32_t overruns;        ///< link
  uint32_t dropped_tx;      ///< link
  uint32_t typed_ok;        ///< valid frames that decode() accepted for their id
  uint32_t typed_bad;       ///< valid frames whose length does not fit their id (-> NACK)
  uint32_t unknown_id;      ///< valid frames with an id the firmware does not know
};

/// Constants of the generated header.
struct fd_proto_info_t {
  uint32_t schema_hash32;
  uint16_t fingerprint16;
  uint16_t protocol_version;
  uint16_t frozen_seed;
  uint8_t max_payload;
  uint8_t max_frame;
  uint8_t max_wire_frame;
  uint8_t param_count;
};

}  // extern "C"

namespace {

constexpr uint16_t kAbiTxCapacity = fd::Link::kMaxTxCapacity;
uint8_t g_tx[kAbiTxCapacity];
fd::Link g_link(g_tx, kAbiTxCapacity);

uint8_t g_scratch_tx[kAbiTxCapacity];

// Decode the typed message of a valid frame and re-encode it into `out` (>= kMaxPayload bytes).
// Returns the payload size, -1 for an unknown id, -2 when decode() refuses the length.
int reencode(const fd::LinkFrame& f, uint8_t* out) {
  switch (f.msg_id) {
#define FD_ABI_CASE(T, id)                                       \
  case id: {                                                     \
    fd::proto::T m = fd::proto::T();                             \
    if (!fd::proto::decode(f.payload, f.len, &m)) return -2;     \
    return fd::proto::encode(m, out);                            \
  }
    FD_PROTO_MESSAGES(FD_ABI_CASE)
#undef FD_ABI_CASE
    default:
      return -1;
  }
}

void copy_counters(const fd::LinkCounters& c, fd_proto_counters* out) {
  out->rx_frames = c.rx_frames;
  out->crc_errors = c.crc_errors;
  out->framing_errors = c.framing_errors;
  out->overruns = c.overruns;
  out->dropped_tx = c.dropped_tx;
}

}  // namespace

extern "C" {

void fd_proto_info(fd_proto_info_t* out) {
  out->schema_hash32 = fd::proto::kSchemaHash32;
  out->fingerprint16 = fd::proto::kSchemaFingerprint16;
  out->protocol_version = fd::proto::kProtocolVersion;
  out->frozen_seed = fd::proto::kFrozenCrcSeed;
  out->max_payload = fd::proto::kMaxPayload;
  out->max_frame = fd::proto::kMaxFrame;
  out->max_wire_frame = fd::proto::kMaxWireFrame;
  out->param_count = fd::params::kCount;
}

uint16_t fd_proto_crc16(const uint8_t* data, size_t len, uint16_t init) {
  return fd::crc16(data, len, init);
}

/// Payload size of a firmware message id, or -1.
int fd_proto_payload_size(uint8_t msg_id) {
  const uint8_t n = fd::proto::payload_size(msg_id);
  return n == fd::proto::kUnknownSize ? -1 : n;
}

/// Row `index` of fd::params::kTable as {id, type, min, max, default}; -1 past the end.
int fd_proto_param_info(uint8_t index, int32_t* out5) {
  if (index >= fd::params::kCount) return -1;
  const fd::params::ParamInfo& p = fd::params::kTable[index];
  out5[0] = p.id;
  out5[1] = p.type;
  out5[2] = p.min;
  out5[3] = p.max;
  out5[4] = p.def;
  return fd::params::index_of(p.id) == index ? 0 : -2;
}

/// Feed wire bytes to a fresh Link, decode every valid frame with the generated decode(),
/// re-encode it with encode() and send it through a second Link with the same seq.
/// Returns the number of bytes written to `out`, or <0: -2 a frame of bad length for its id,
/// -3 an unknown id, -4 `out` too small, -5 the TX link refused the frame.
int fd_proto_roundtrip(const uint8_t* frame, size_t len, uint8_t* out, size_t out_cap) {
  static uint8_t rx_tx[fd::proto::kMaxWireFrame];
  fd::Link rx(rx_tx, sizeof rx_tx);
  fd::Link tx(g_scratch_tx, kAbiTxCapacity);
  size_t written = 0;
  for (size_t i = 0; i < len; ++i) {
    fd::LinkFrame f;
    if (!rx.feed(frame[i], &f)) continue;
    uint8_t payload[fd::proto::kMaxPayload];
    const int n = reencode(f, payload);
    if (n == -1) return -3;
    if (n < 0) return -2;
    tx.set_tx_seq(f.seq);
    if (!tx.send(f.msg_id, payload, static_cast<uint8_t>(n))) return -5;
    const uint16_t avail = tx.tx_available();
    if (written + avail > out_cap) return -4;
    written += tx.tx_pop(out + written, avail);
  }
  return static_cast<int>(written);
}

/// Feed arbitrary bytes to a fresh Link; count frames and errors. Returns frames accepted.
uint32_t fd_proto_fuzz_feed(const uint8_t* bytes, size_t len, fd_proto_counters* counters) {
  static uint8_t tx[fd::proto::kMaxWireFrame];
  fd::Link link(tx, sizeof tx);
  fd_proto_counters c = fd_proto_counters();
  for (size_t i = 0; i < len; ++i) {
    fd::LinkFrame f;
    if (!link.feed(bytes[i], &f)) continue;
    uint8_t payload[fd::proto::kMaxPayload];
    const int n = reencode(f, payload);
    if (n >= 0) {
      ++c.typed_ok;
    } else if (n == -1) {
      ++c.unknown_id;
    } else {
      ++c.typed_bad;
    }
  }
  copy_counters(link.counters(), &c);
  if (counters != nullptr) *counters = c;
  return c.rx_frames;
}

// ---- one persistent link, to test TX ring behaviour and poll() ----

/// Recreate the persistent link with a TX ring of `tx_capacity` (<= 255, fd::Link::kMaxTxCapacity) bytes and a CRC
/// fingerprint. Returns 0, or -1 if the capacity is too large.
int fd_proto_link_reset(uint16_t tx_capacity, uint16_t fingerprint) {
  if (tx_capacity > kAbiTxCapacity) return -1;
  g_link = fd::Link(g_tx, tx_capacity, fingerprint);
  return 0;
}

/// Feed bytes using feed()+poll(); writes up to `cap` (msg_id, seq, len) triples to `frames`
/// and returns the number of frames.
uint32_t fd_proto_link_feed(const uint8_t* bytes, size_t len, uint8_t* frames, size_t cap) {
  uint32_t n = 0;
  for (size_t i = 0; i < len; ++i) {
    if (!g_link.feed(bytes[i])) continue;
    fd::LinkFrame f;
    if (!g_link.poll(&f)) continue;
    if (3u * n + 3u <= cap) {
      frames[3 * n] = f.msg_id;
      frames[3 * n + 1] = f.seq;
      frames[3 * n + 2] = f.len;
    }
    ++n;
  }
  return n;
}

/// Feed bytes with feed() only, never poll() (frames left pending count as overruns).
void fd_proto_link_feed_no_poll(const uint8_t* bytes, size_t len) {
  for (size_t i = 0; i < len; ++i) g_link.feed(bytes[i]);
}

int fd_proto_link_send(uint8_t msg_id, const uint8_t* payload, uint8_t len) {
  return g_link.send(msg_id, payload, len) ? 1 : 0;
}

uint16_t fd_proto_link_tx_available(void) { return g_link.tx_available(); }

uint16_t fd_proto_link_tx_pop(uint8_t* buf, uint16_t cap) { return g_link.tx_pop(buf, cap); }

void fd_proto_link_counters(fd_proto_counters* out) {
  *out = fd_proto_counters();
  copy_counters(g_link.counters(), out);
}

}  // extern "C"
