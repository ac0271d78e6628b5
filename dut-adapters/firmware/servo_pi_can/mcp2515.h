/*
 * A small MCP2515 driver for avr-libc on the Arduino Mega 2560 (hilbench's servo_pi_can
 * firmware). SPI master on the MCU's own pins (SS/PB0 as chip select, SCK PB1, MOSI PB2,
 * MISO PB3); the controller's INT output on PE4 (the Mega's pin 2, where CAN shields wire it).
 * Register and instruction names follow the Microchip datasheet (DS20001801).
 */
#ifndef HB_MCP2515_H
#define HB_MCP2515_H

#include <stdint.h>

/* Instructions (DS Table 12-1). */
#define MCP_RESET 0xC0
#define MCP_READ 0x03
#define MCP_WRITE 0x02
#define MCP_READ_RX 0x90
#define MCP_LOAD_TX 0x40
#define MCP_RTS 0x80
#define MCP_READ_STATUS 0xA0
#define MCP_BIT_MODIFY 0x05

/* Registers (DS Table 11-1). */
#define MCP_CANSTAT 0x0E
#define MCP_CANCTRL 0x0F
#define MCP_RXM0SIDH 0x20
#define MCP_RXM1SIDH 0x24
#define MCP_CNF3 0x28
#define MCP_CNF2 0x29
#define MCP_CNF1 0x2A
#define MCP_CANINTE 0x2B
#define MCP_CANINTF 0x2C
#define MCP_EFLG 0x2D
#define MCP_TXB0CTRL 0x30
#define MCP_RXB0CTRL 0x60
#define MCP_RXB1CTRL 0x70

#define MCP_MODE_NORMAL 0x00
#define MCP_MODE_CONFIG 0x80

typedef struct mcp_frame {
    uint16_t id; /* standard 11-bit identifier */
    uint8_t len;
    uint8_t data[8];
} mcp_frame;

/* SPI on, the controller reset, bit timing CNF1..3, acceptance of two standard ids (0: none
   filtered out), RX interrupts on INT, normal mode. 0 on success, -1 if the controller never
   answers (CANSTAT does not reach the mode asked for). */
int8_t mcp_init(uint8_t cnf1, uint8_t cnf2, uint8_t cnf3, uint16_t id_a, uint16_t id_b);

/* INT is low: a frame is waiting. */
uint8_t mcp_pending(void);

/* Takes the oldest waiting frame into `f`; 0 if there was none. */
uint8_t mcp_receive(mcp_frame *f);

/* Sends `f` from transmit buffer `buffer` (0..2); -1 if that buffer is still busy. */
int8_t mcp_send(uint8_t buffer, const mcp_frame *f);

uint8_t mcp_read(uint8_t address);

#endif
