/* The MCP2515 driver of servo_pi_can: see mcp2515.h. */
#include "mcp2515.h"

#include <avr/io.h>
#include <util/delay.h>

#define CS_LOW() (PORTB &= ~(1 << PB0))
#define CS_HIGH() (PORTB |= (1 << PB0))

static uint8_t spi(uint8_t b) {
    SPDR = b;
    while (!(SPSR & (1 << SPIF))) {
    }
    return SPDR;
}

uint8_t mcp_read(uint8_t address) {
    CS_LOW();
    spi(MCP_READ);
    spi(address);
    uint8_t v = spi(0);
    CS_HIGH();
    return v;
}

static void mcp_write(uint8_t address, const uint8_t *v, uint8_t n) {
    CS_LOW();
    spi(MCP_WRITE);
    spi(address);
    while (n--) spi(*v++);
    CS_HIGH();
}

static void mcp_modify(uint8_t address, uint8_t mask, uint8_t v) {
    CS_LOW();
    spi(MCP_BIT_MODIFY);
    spi(address);
    spi(mask);
    spi(v);
    CS_HIGH();
}

static int8_t mcp_mode(uint8_t mode) {
    mcp_modify(MCP_CANCTRL, 0xE0, mode);
    for (uint8_t i = 0; i < 100; i++) {
        if ((mcp_read(MCP_CANSTAT) & 0xE0) == mode) return 0;
        _delay_us(10);
    }
    return -1;
}

/* A standard id in the SIDH, SIDL layout (DS Register 4-4/4-5), EXIDE clear. */
static void sid(uint16_t id, uint8_t *r) {
    r[0] = (uint8_t)(id >> 3);
    r[1] = (uint8_t)((id & 7) << 5);
    r[2] = 0;
    r[3] = 0;
}

int8_t mcp_init(uint8_t cnf1, uint8_t cnf2, uint8_t cnf3, uint16_t id_a, uint16_t id_b) {
    DDRB |= (1 << PB0) | (1 << PB1) | (1 << PB2);
    CS_HIGH();
    DDRE &= ~(1 << PE4);
    PORTE |= (1 << PE4); /* pull-up on INT */
    SPCR = (1 << SPE) | (1 << MSTR); /* mode 0,0, F_CPU/4 ... */
    SPSR = (1 << SPI2X);              /* ... doubled: 8 MHz, under the MCP2515's 10 MHz */

    CS_LOW();
    spi(MCP_RESET);
    CS_HIGH();
    _delay_us(50); /* DS 12.2: the oscillator start-up after RESET */
    if ((mcp_read(MCP_CANSTAT) & 0xE0) != MCP_MODE_CONFIG) return -1;

    uint8_t cnf[3] = {cnf3, cnf2, cnf1}; /* CNF3, CNF2, CNF1 are at 0x28, 0x29, 0x2A */
    mcp_write(MCP_CNF3, cnf, 3);

    /* Masks: all 11 SID bits, no data-byte filtering. Filters 0, 1 (RXB0) and 2..5 (RXB1): the
       two ids; RXB0 rolls over into RXB1 when full (BUKT). id_a = 0: accept everything. */
    uint8_t r[4];
    if (id_a == 0) {
        mcp_modify(MCP_RXB0CTRL, 0x64, 0x64);
        mcp_modify(MCP_RXB1CTRL, 0x60, 0x60);
    } else {
        sid(0x7FF, r);
        mcp_write(MCP_RXM0SIDH, r, 4);
        mcp_write(MCP_RXM1SIDH, r, 4);
        static const uint8_t filters[6] = {0x00, 0x04, 0x08, 0x10, 0x14, 0x18};
        for (uint8_t k = 0; k < 6; k++) {
            sid((k & 1) ? id_b : id_a, r);
            mcp_write(filters[k], r, 4);
        }
        mcp_modify(MCP_RXB0CTRL, 0x64, 0x04);
        mcp_modify(MCP_RXB1CTRL, 0x60, 0x00);
    }
    uint8_t inte = 0x03; /* RX0IE, RX1IE */
    mcp_write(MCP_CANINTE, &inte, 1);
    return mcp_mode(MCP_MODE_NORMAL);
}

uint8_t mcp_pending(void) { return !(PINE & (1 << PE4)); }

uint8_t mcp_receive(mcp_frame *f) {
    CS_LOW();
    spi(MCP_READ_STATUS);
    uint8_t status = spi(0);
    CS_HIGH();
    uint8_t n;
    if (status & 0x01) n = 0;
    else if (status & 0x02) n = 1;
    else return 0;
    /* READ RX BUFFER from SIDH; the buffer's RXnIF clears when CS rises. */
    CS_LOW();
    spi(MCP_READ_RX | (uint8_t)(n << 2));
    uint8_t sidh = spi(0), sidl = spi(0);
    spi(0);
    spi(0);
    uint8_t dlc = spi(0) & 0x0F;
    if (dlc > 8) dlc = 8;
    for (uint8_t i = 0; i < dlc; i++) f->data[i] = spi(0);
    CS_HIGH();
    f->id = (uint16_t)((uint16_t)sidh << 3 | sidl >> 5);
    f->len = dlc;
    return 1;
}

int8_t mcp_send(uint8_t buffer, const mcp_frame *f) {
    uint8_t ctrl = (uint8_t)(MCP_TXB0CTRL + 0x10 * buffer);
    if (mcp_read(ctrl) & 0x08) return -1; /* TXREQ: the previous frame is not out yet */
    uint8_t r[4];
    sid(f->id, r);
    CS_LOW();
    spi(MCP_LOAD_TX | (uint8_t)(buffer << 1)); /* from TXBnSIDH */
    for (uint8_t i = 0; i < 4; i++) spi(r[i]);
    spi(f->len);
    for (uint8_t i = 0; i < f->len; i++) spi(f->data[i]);
    CS_HIGH();
    CS_LOW();
    spi(MCP_RTS | (uint8_t)(1 << buffer));
    CS_HIGH();
    return 0;
}
