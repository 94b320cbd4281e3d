// link_selftest.cpp: runs the core's Link::send (firmware/core/link.cpp, built for the ATmega328P
// with the firmware's flags, so its AVR assembly payload loop is the code under test) on frames
// placed in RAM by the simavr test (test_link_avr.py). Protocol: the test writes the payload
// into fd_t_payload, its length, msg_id, seq, the ring's capacity and the ring position to start
// at, then sets fd_t_cmd to 1 and runs until the program has cleared it. The program moves the
// ring to that position with filler frames it pops again, sends the frame and pops its wire bytes
// into fd_t_out (fd_t_out_len of them; 0 when send() refused the frame).
#include <stdint.h>

#include "link.h"

extern "C" {
volatile uint8_t fd_t_cmd;
uint8_t fd_t_len;
uint8_t fd_t_msg_id;
uint8_t fd_t_seq;
uint8_t fd_t_cap;
uint8_t fd_t_start;
uint8_t fd_t_out_len;
uint8_t fd_t_payload[80];
uint8_t fd_t_out[96];
}

namespace {

uint8_t g_ring[255];
uint8_t g_filler[80];

// Advance the (empty) ring's head and tail by `wire` bytes with one frame of that wire size.
void advance(fd::Link* link, uint8_t wire) {
    uint8_t sink[96];
    link->send(0x42, g_filler, static_cast<uint8_t>(wire - fd::Link::wire_size(0)));
    link->tx_pop(sink, sizeof sink);
}

}  // namespace

int main(void) {
    for (uint8_t i = 0; i < sizeof g_filler; ++i) g_filler[i] = static_cast<uint8_t>(i * 37u + 1u);
    for (;;) {
        if (fd_t_cmd == 0) continue;
        fd::Link link(g_ring, fd_t_cap);
        // Reach fd_t_start with frames of 6..75 wire bytes (the position counts modulo cap).
        const uint8_t lo = fd::Link::wire_size(0);
        const uint8_t hi = fd::Link::wire_size(fd::proto::kMaxPayload);
        uint16_t left = fd_t_start;
        if (left != 0 && left < lo) left = static_cast<uint16_t>(left + fd_t_cap);
        while (left != 0) {
            uint16_t w = left <= hi ? left : hi;
            if (left - w != 0 && left - w < lo) w = static_cast<uint16_t>(w - lo);
            advance(&link, static_cast<uint8_t>(w));
            left = static_cast<uint16_t>(left - w);
        }
        link.set_tx_seq(fd_t_seq);
        fd_t_out_len = 0;
        if (link.send(fd_t_msg_id, fd_t_payload, fd_t_len)) {
            fd_t_out_len = static_cast<uint8_t>(link.tx_pop(fd_t_out, sizeof fd_t_out));
        }
        fd_t_cmd = 0;
    }
}
