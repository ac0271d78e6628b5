# Builds the servo PI firmware (servo_pi.c) with Debian's gcc-avr and avr-libc.
#
#   make                         servo_pi.elf, Kp = 2, Ki = 0.5 (003 Table 8's first pair)
#   make KP=1.2 KI=0.2           other gains (any C number: the source casts them to float)
#   make OUTPUT_LIMIT=15         the PI's output clamp, servo-write units (default 90)
#   make DEFECT=no_anti_windup   the planted defect: the integrator runs on while the output is
#                                clamped (scenarios/servo/windup_avr.toml catches it)
#   make OUT=/tmp/x.elf          where the ELF goes
#   make MCU=atmega328p          for an Uno (OC1A on PB1; pulse and tick from Timer1's interrupts)
#   make PULSE=isr               the Mega with the Uno's interrupt-made pulse (see servo_pi.c)
MCU ?= atmega2560
F_CPU ?= 16000000UL
KP ?= 2.0
KI ?= 0.5
OUTPUT_LIMIT ?= 90.0
OUT ?= servo_pi.elf
DEFECT ?=
PULSE ?=
CC = avr-gcc
CFLAGS = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -Wall -Wextra -Werror \
	-DKP=$(KP) -DKI=$(KI) -DOUTPUT_LIMIT=$(OUTPUT_LIMIT)
ifeq ($(PULSE),isr)
CFLAGS += -DISR_PULSE
endif
ifeq ($(DEFECT),no_anti_windup)
CFLAGS += -DNO_ANTI_WINDUP
endif

$(OUT): servo_pi.c Makefile
	$(CC) $(CFLAGS) -o $@ servo_pi.c

.PHONY: clean
clean:
	rm -f servo_pi.elf
