# firmware.mk: the Uno firmware (avr-gcc, avr-libc only), the simavr harness and its benchmark.
# Included from the top Makefile; every variable is FW_-prefixed. Targets:
#   firmware          $(FW_BUILD)/firmware.elf and .hex; prints flash/RAM, fails over budget
#   firmware-sources  the source set (one path a line; tests compare it with platformio.ini)
#   harness           build/sim/libfd_simavr.so (ctypes library on libsimavr)
#   bootloader        build/bootloader/optiboot_atmega328.hex (the Uno's Optiboot, for simavr)
#   bench-firmware    tick and latency timing of the hybrid controller in simavr (bench/bench_firmware.py)
# Options: FW_DRIVER=L298N|TB6612|DRV8833, FW_DEFS="-DNAME=value ...", FW_BUILD=dir.

FW_DRIVER ?= L298N
FW_DEFS   ?=
FW_BUILD  ?= build/firmware
FW_CXX    ?= avr-g++
FW_CC     ?= avr-gcc
FW_SIZE   ?= avr-size
FW_OBJCOPY ?= avr-objcopy
FW_FLASH_MAX ?= 18432
FW_RAM_MAX   ?= 1024

FW_SRCS := $(sort $(wildcard firmware/uno/*.cpp)) $(sort $(wildcard firmware/core/*.cpp))
# Size over speed (flash is the Uno's tighter budget): -mcall-prologues saves/restores registers
# through shared library routines; without -fno-inline-functions-called-once LTO inlines every
# single-caller function into main and the image grows by ~2.8 KB. Small functions (the
# q-format conversions, rate limits, clamps) are inlined: +380 B, -2,500 cycles a step (the
# former -fno-inline-small-functions paid a call and argument shuffle for each of them).
# -mrelax lets the linker shorten call/jmp to rcall/rjmp where the target is in reach (-400 B).
# -mstrict-X keeps gcc from using X for base+offset addressing the AVR does not have (each such
# access costs an adiw/sbiw pair): -120 B, -26 cycles a step.
FW_OPTFLAGS ?= -mcall-prologues -fno-inline-functions-called-once -fno-tree-switch-conversion \
	-mrelax -mstrict-X
FW_INCS := -Ifirmware/core -Ifirmware/generated -Ifirmware/hal/avr -Ifirmware/uno
FW_CXXFLAGS := -mmcu=atmega328p -DF_CPU=16000000L -Os -flto -ffunction-sections -fdata-sections \
	-std=gnu++14 -fno-exceptions -fno-threadsafe-statics -Wall -Wextra -Werror $(FW_OPTFLAGS) \
	-DFD_MOTOR_DRIVER=FD_DRIVER_$(FW_DRIVER) $(FW_DEFS) $(FW_INCS)
# gcc 5.4's LTO pass reports -Wmaybe-uninitialized false positives across inlined calls
# (an out-parameter filled only when the callee returns true); the per-file compiles keep it.
FW_LDFLAGS := -Wl,--gc-sections -fuse-linker-plugin -Wno-maybe-uninitialized
FW_OBJS := $(patsubst %.cpp,$(FW_BUILD)/obj/%.o,$(FW_SRCS))
FW_ELF  := $(FW_BUILD)/firmware.elf
FW_HEX  := $(FW_BUILD)/firmware.hex
# Rebuild everything when the flags change (driver, FW_DEFS): the stamp is rewritten only then.
FW_STAMP := $(FW_BUILD)/flags.txt
FW_FLAGS_NOW := $(FW_CXX) $(FW_CXXFLAGS) $(FW_LDFLAGS)

FW_SIM_BUILD  ?= build/sim
FW_SIM_CC     ?= cc
FW_SIM_LIB    := $(FW_SIM_BUILD)/libfd_simavr.so
FW_SIM_SRCS   := $(sort $(wildcard sim/harness/*.c))
FW_SIM_HDRS   := $(sort $(wildcard sim/harness/*.h))
FW_SIM_CFLAGS := -O2 -std=gnu11 -fPIC -shared -Wall -Wextra -Werror \
	-I/usr/include/simavr -I/usr/include/simavr/parts
FW_SIM_LIBS   := -lsimavrparts -lsimavr -lutil -lpthread

.PHONY: firmware firmware-elf firmware-sources firmware-flags firmware-tools harness harness-tools \
	bootloader bench-firmware FORCE

# The Debian packages each part needs: installed when missing and root (tools/apt-install.sh;
# `make setup` installs everything in tools/apt-packages.txt), otherwise named with the command.
FW_APT  := gcc-avr binutils-avr avr-libc
FW_SIM_APT := gcc libsimavr-dev libsimavrparts1 simavr

firmware-tools:
	@tools/apt-install.sh $(FW_APT)

harness-tools:
	@tools/apt-install.sh $(FW_SIM_APT)

# The ELF and HEX without the budget check (tests run the ELF even when it is over budget).
firmware-elf: $(FW_HEX)

firmware: firmware-elf
	@$(FW_SIZE) $(FW_ELF) | awk -v fmax=$(FW_FLASH_MAX) -v rmax=$(FW_RAM_MAX) -v elf=$(FW_ELF) \
	  'NR == 2 { flash = $$1 + $$2; ram = $$2 + $$3; \
	    printf "%s: flash %d / %d B (%.1f %%), static RAM %d / %d B (%.1f %%)\n", \
	      elf, flash, fmax, 100 * flash / fmax, ram, rmax, 100 * ram / rmax; \
	    if (flash > fmax || ram > rmax) { print "firmware over budget" > "/dev/stderr"; exit 1 } }'

firmware-sources:
	@printf '%s\n' $(FW_SRCS)

# The compile and link flags (tests check platformio.ini uses the same ones).
firmware-flags:
	@printf '%s\n' $(FW_CXXFLAGS) $(FW_LDFLAGS)

$(FW_STAMP): FORCE
	@mkdir -p $(@D)
	@if [ "$$(cat $@ 2>/dev/null)" != '$(FW_FLAGS_NOW)' ]; then echo '$(FW_FLAGS_NOW)' > $@; fi

$(FW_BUILD)/obj/%.o: %.cpp $(FW_STAMP) | firmware-tools
	@mkdir -p $(@D)
	$(FW_CXX) $(FW_CXXFLAGS) -MMD -MP -c $< -o $@

$(FW_ELF): $(FW_OBJS)
	$(FW_CXX) $(FW_CXXFLAGS) $(FW_LDFLAGS) $(FW_OBJS) -o $@

$(FW_HEX): $(FW_ELF)
	$(FW_OBJCOPY) -O ihex -R .eeprom $< $@

-include $(FW_OBJS:.o=.d)

harness: $(FW_SIM_LIB)

$(FW_SIM_LIB): $(FW_SIM_SRCS) $(FW_SIM_HDRS) | harness-tools
	@mkdir -p $(@D)
	$(FW_SIM_CC) $(FW_SIM_CFLAGS) $(FW_SIM_SRCS) -o $@ $(FW_SIM_LIBS)

# The Uno's bootloader, built from the Optiboot source that Debian's arduino-core-avr ships, so
# that `fuzzydrive simavr --bootloader` is a board avrdude can flash. The same flags as Optiboot's
# own Makefile for atmega328 but LED_START_FLASHES=0: with the three start-up flashes avr-gcc 5.4
# makes 532 bytes, more than the 512-byte boot section (the prebuilt optiboot_atmega328.hex in
# the same package is that 532-byte build; its last 20 bytes lie past the end of flash, where
# appStart and watchdogConfig would be). Without the flashes it is 496 bytes.
FW_OPTIBOOT_SRC ?= /usr/share/arduino/hardware/arduino/avr/bootloaders/optiboot
FW_BOOT_BUILD   ?= build/bootloader
FW_BOOT_HEX     := $(FW_BOOT_BUILD)/optiboot_atmega328.hex
FW_BOOT_FLAGS   := -Os -fno-inline-small-functions -fno-split-wide-types -mmcu=atmega328p \
	-DF_CPU=16000000L -DBAUD_RATE=115200 -DLED_START_FLASHES=0 \
	-Wl,--section-start=.text=0x7e00 -Wl,--section-start=.version=0x7ffe \
	-Wl,--relax -Wl,--gc-sections -nostartfiles -nostdlib

bootloader: $(FW_BOOT_HEX)

$(FW_BOOT_HEX): | firmware-tools
	@test -f $(FW_OPTIBOOT_SRC)/optiboot.c || { echo "$(FW_OPTIBOOT_SRC)/optiboot.c not found: install arduino-core-avr" >&2; exit 1; }
	@mkdir -p $(@D)
	$(FW_CC) $(FW_BOOT_FLAGS) -I$(FW_OPTIBOOT_SRC) $(FW_OPTIBOOT_SRC)/optiboot.c -o $(FW_BOOT_BUILD)/optiboot_atmega328.elf
	@size=$$($(FW_SIZE) -A $(FW_BOOT_BUILD)/optiboot_atmega328.elf | awk '$$1 == ".text" { print $$2 }'); \
	  if [ "$$size" -gt 510 ]; then echo "optiboot: $$size B of text, over the 510 B before its version word" >&2; exit 1; fi
	$(FW_OBJCOPY) -O ihex $(FW_BOOT_BUILD)/optiboot_atmega328.elf $@

FW_PY ?= $(if $(wildcard .venv/bin/python),.venv/bin/python,python3)

# On the ELF whatever its size (the bench prints flash and RAM against the budgets; `make firmware`
# is the gate): over budget the figures are still wanted.
bench-firmware: firmware-elf harness
	$(FW_PY) bench/bench_firmware.py --elf $(FW_ELF)

FORCE:
