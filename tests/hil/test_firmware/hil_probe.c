/* A tiny ATmega2560 probe firmware that brings up the HIL harness without the real firmware:
 * one-letter commands on UART0 (500000 baud, U2X) exercise each wire of the harness and answer
 * with raw bytes. Polling only, every wait bounded. Built by tests/hil/CMakeLists.txt with
 * avr-gcc -mmcu=atmega2560 -Os (no .mmcu section). */
#include <avr/io.h>
#include <stdint.h>

#define WAIT_LIMIT 20000u

static void uart0_put(uint8_t b) {
  while (!(UCSR0A & (1 << UDRE0))) {
  }
  UDR0 = b;
}

static int uart0_get(void) {
  uint16_t n = 0;
  while (!(UCSR0A & (1 << RXC0))) {
    if (++n == 0) return -1; /* ~65k polls */
  }
  return UDR0;
}

static uint8_t twi_wait(void) {
  uint16_t n = 0;
  while (!(TWCR & (1 << TWINT))) {
    if (++n > WAIT_LIMIT) return 0xFF;
  }
  return TWSR & 0xF8;
}

static uint8_t twi_start(uint8_t addr_rw) {
  TWCR = (1 << TWINT) | (1 << TWSTA) | (1 << TWEN);
  twi_wait();
  TWDR = addr_rw;
  TWCR = (1 << TWINT) | (1 << TWEN);
  return twi_wait();
}

static uint8_t twi_write(uint8_t b) {
  TWDR = b;
  TWCR = (1 << TWINT) | (1 << TWEN);
  return twi_wait();
}

static uint8_t twi_read(uint8_t ack) {
  TWCR = (1 << TWINT) | (1 << TWEN) | (ack ? (1 << TWEA) : 0);
  twi_wait();
  return TWDR;
}

static void twi_stop(void) { TWCR = (1 << TWINT) | (1 << TWSTO) | (1 << TWEN); }

/* Reads n registers of I2C device dev from reg into UART0; the address status first. */
static void twi_dump(uint8_t dev, uint8_t reg, uint8_t n) {
  uint8_t st = twi_start((uint8_t)(dev << 1));
  uart0_put(st);
  if (st != 0x18) {
    twi_stop();
    return;
  }
  twi_write(reg);
  twi_start((uint8_t)((dev << 1) | 1));
  for (uint8_t i = 0; i < n; ++i) uart0_put(twi_read(i + 1 < n));
  twi_stop();
}

static void twi_set(uint8_t dev, uint8_t reg, uint8_t v) {
  twi_start((uint8_t)(dev << 1));
  twi_write(reg);
  twi_write(v);
  twi_stop();
}

static uint16_t adc_read(uint8_t ch) {
  ADMUX = (1 << REFS0) | (ch & 7);
  ADCSRB = 0;
  ADCSRA = (1 << ADEN) | (1 << ADSC) | 7;
  uint16_t n = 0;
  while (ADCSRA & (1 << ADSC)) {
    if (++n > WAIT_LIMIT) break;
  }
  return ADC;
}

/* Sends a Dynamixel packet on UART2 with PG5 high, then listens for `want` bytes. */
static void dxl_transact(const uint8_t* p, uint8_t n, uint8_t want) {
  PORTG |= (1 << 5);
  UCSR2A |= (1 << TXC2);
  for (uint8_t i = 0; i < n; ++i) {
    while (!(UCSR2A & (1 << UDRE2))) {
    }
    UDR2 = p[i];
  }
  while (!(UCSR2A & (1 << TXC2))) {
  }
  PORTG &= (uint8_t) ~(1 << 5);
  uint8_t got = 0;
  uint16_t n_wait = 0;
  while (got < want && n_wait < WAIT_LIMIT) {
    if (UCSR2A & (1 << RXC2)) {
      uart0_put(UDR2);
      ++got;
      n_wait = 0;
    } else {
      ++n_wait;
    }
  }
  uart0_put(got);
}

int main(void) {
  UCSR0A = (1 << U2X0);
  UBRR0 = 3; /* 500000 baud at 16 MHz with U2X */
  UCSR0B = (1 << RXEN0) | (1 << TXEN0);
  UCSR0C = (1 << UCSZ01) | (1 << UCSZ00);
  UCSR2A = (1 << U2X2);
  UBRR2 = 1; /* 1 Mbps */
  UCSR2B = (1 << RXEN2) | (1 << TXEN2);
  UCSR2C = (1 << UCSZ21) | (1 << UCSZ20);
  DDRG |= (1 << 5);
  DDRA |= (1 << 0) | (1 << 1);
  DDRH |= (1 << 3);
  PORTD |= (1 << 2); /* bump pull-up */
  TWBR = 12;         /* 400 kHz */
  TWSR = 0;
  /* Timer4 fast PWM 8-bit on OC4A, prescaler 8. */
  TCCR4A = (1 << COM4A1) | (1 << WGM40);
  TCCR4B = (1 << WGM42) | (1 << CS41);
  OCR4A = 0;
  uart0_put('R');
  uart0_put(MCUSR);
  MCUSR = 0;
  for (;;) {
    int c = uart0_get();
    if (c < 0) continue;
    switch (c) {
      case 'E': { /* echo one byte, +1 */
        int v = uart0_get();
        uart0_put((uint8_t)(v + 1));
        break;
      }
      case 'P': { /* motor: duty byte, direction byte (bit0 IN1, bit1 IN2) */
        int duty = uart0_get();
        int dir = uart0_get();
        OCR4A = (uint8_t)duty;
        PORTA = (uint8_t)((PORTA & ~3) | (dir & 3));
        uart0_put('p');
        break;
      }
      case 'A': { /* ADC channel -> 2 bytes little-endian */
        int ch = uart0_get();
        uint16_t v = adc_read((uint8_t)ch);
        uart0_put((uint8_t)(v & 0xff));
        uart0_put((uint8_t)(v >> 8));
        break;
      }
      case 'B':
        uart0_put((PIND >> 2) & 1);
        break;
      case 'W': /* MPU9250 WHO_AM_I */
        twi_dump(0x68, 0x75, 1);
        break;
      case 'G': /* +-4 g, then accel x/y/z big-endian */
        twi_set(0x68, 0x1C, 1 << 3);
        twi_dump(0x68, 0x3B, 6);
        break;
      case 'K': /* AK8963 WIA without bypass, then with bypass, then continuous 16-bit data */
        twi_dump(0x0C, 0x00, 1);
        twi_set(0x68, 0x37, 0x02);
        twi_dump(0x0C, 0x00, 1);
        twi_set(0x0C, 0x0A, 0x16);
        break;
      case 'k': /* AK8963 ST1, HXL..HZH, ST2 */
        twi_dump(0x0C, 0x02, 8);
        break;
      case 'D': { /* ping the servo: expect 6 status bytes */
        const uint8_t ping[] = {0xFF, 0xFF, 0x01, 0x02, 0x01, 0xFB};
        dxl_transact(ping, sizeof ping, 6);
        break;
      }
      case 'S': { /* write goal position 0x0320 = 800 to id 1: expect 6 status bytes */
        uint8_t w[] = {0xFF, 0xFF, 0x01, 0x05, 0x03, 0x1E, 0x20, 0x03, 0};
        uint8_t sum = 0;
        for (uint8_t i = 2; i < 8; ++i) sum += w[i];
        w[8] = (uint8_t)~sum;
        dxl_transact(w, sizeof w, 6);
        break;
      }
      case 'H': /* hang: the harness must still run (time passes) */
        for (;;) {
        }
      default:
        uart0_put('?');
        break;
    }
  }
}
