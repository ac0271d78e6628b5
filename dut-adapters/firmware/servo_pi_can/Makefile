# Builds the servo PI over CAN (servo_pi_can.c + the MCP2515 driver mcp2515.c) with Debian's
# gcc-avr and avr-libc, for the Mega 2560 and a 16 MHz MCP2515 shield.
#
#   make                         servo_pi_can.elf, Kp = 2, Ki = 0.5, 500 kbit/s
#   make KP=1.2 KI=0.2           other gains
#   make OUTPUT_LIMIT=15         the PI's output clamp, servo-write units (default 90)
#   make CNF1=0x00 CNF2=0x90 CNF3=0x02   other bit timing (here 1 Mbit/s at 16 MHz)
#   make DEFECT=no_init          never initialises the MCP2515 (its trial ends: no frames)
#   make DEFECT=wrong_bitrate    the 8 MHz module's 500 kbit/s settings on the 16 MHz shield:
#                                1 Mbit/s on a 500 kbit/s bus (error frames, error-passive)
#   make OUT=/tmp/x.elf          where the ELF goes
MCU ?= atmega2560
F_CPU ?= 16000000UL
KP ?= 2.0
KI ?= 0.5
OUTPUT_LIMIT ?= 90.0
CNF1 ?= 0x00
CNF2 ?= 0xF0
CNF3 ?= 0x86
OUT ?= servo_pi_can.elf
DEFECT ?=
CC = avr-gcc
CFLAGS = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu11 -Wall -Wextra -Werror \
	-DKP=$(KP) -DKI=$(KI) -DOUTPUT_LIMIT=$(OUTPUT_LIMIT)
ifeq ($(DEFECT),no_init)
CFLAGS += -DNO_INIT
else ifeq ($(DEFECT),wrong_bitrate)
CFLAGS += -DCNF1=0x00 -DCNF2=0x90 -DCNF3=0x02
else ifeq ($(DEFECT),)
CFLAGS += -DCNF1=$(CNF1) -DCNF2=$(CNF2) -DCNF3=$(CNF3)
else
$(error unknown DEFECT=$(DEFECT): allowed no_init, wrong_bitrate)
endif

$(OUT): servo_pi_can.c mcp2515.c mcp2515.h Makefile
	$(CC) $(CFLAGS) -o $@ servo_pi_can.c mcp2515.c -lm

.PHONY: clean
clean:
	rm -f servo_pi_can.elf
