/*
 * Test harness: run an Arduino Uno firmware (Intel hex) in simavr's atmega328p at 16 MHz,
 * bridge UART0 to a pty, and report every high pulse on the watched Arduino pins.
 *
 *   servo_harness FIRMWARE.hex PIN [PIN ...]
 *
 * stdout, one line each (line-buffered):
 *   PTY <path>                       the slave end to open with pyserial, once, first
 *   P <pin> <width_cycles> <cycle>   a pulse on <pin> ended at CPU cycle <cycle>
 *   T <cycle>                        every 20 ms of simulated time: a clock for "no pulse"
 * Widths are in CPU cycles (16 per microsecond), so the reader gets exact numbers no
 * matter how fast the simulator runs relative to the wall clock.
 *
 * Two uart_pty bugs are worked around (see docs/hardware.md): the slave end is held open
 * here in raw mode, so reading the master never fails with EIO while no client is
 * connected; and the process leaves with _exit(), because uart_pty's stop routine joins a
 * thread that never returns. It also leaves when its parent dies.
 *
 * Test-only: links GPL-3 libsimavr and is never part of the eyehand wheel.
 */
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "avr_ioport.h"
#include "sim_avr.h"
#include "sim_hex.h"
#include "uart_pty.h"

static volatile sig_atomic_t stop_requested;
static avr_t *avr;
static uart_pty_t uart_pty;

struct watch {
    int pin;                  /* Arduino pin number */
    int level;
    avr_cycle_count_t rise;
};

static void on_signal(int sig) { (void)sig; stop_requested = 1; }

static void pin_changed(struct avr_irq_t *irq, uint32_t value, void *param)
{
    struct watch *w = param;
    (void)irq;
    value = value ? 1 : 0;
    if (value && !w->level)
        w->rise = avr->cycle;
    else if (!value && w->level && w->rise)
        printf("P %d %llu %llu\n", w->pin, (unsigned long long)(avr->cycle - w->rise),
               (unsigned long long)avr->cycle);
    w->level = value;
}

/* Uno: D0-D7 are PD0-PD7, D8-D13 are PB0-PB5. */
static int pin_port(int pin, char *port, int *bit)
{
    if (pin >= 0 && pin <= 7) { *port = 'D'; *bit = pin; return 0; }
    if (pin >= 8 && pin <= 13) { *port = 'B'; *bit = pin - 8; return 0; }
    return -1;
}

static int load_hex(const char *path)
{
    ihex_chunk_p chunks = NULL;
    int n = read_ihex_chunks(path, &chunks);
    if (n <= 0) return -1;
    for (int i = 0; i < n; i++) {
        /* Chunks at or above 1 MiB are EEPROM/fuse sections in avr-objcopy's layout. */
        if (chunks[i].baseaddr + chunks[i].size > avr->flashend + 1) continue;
        memcpy(avr->flash + chunks[i].baseaddr, chunks[i].data, chunks[i].size);
        if (chunks[i].baseaddr + chunks[i].size > avr->codeend)
            avr->codeend = chunks[i].baseaddr + chunks[i].size;
    }
    free_ihex_chunks(chunks);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: %s FIRMWARE.hex PIN [PIN ...]\n", argv[0]);
        return 2;
    }
    setvbuf(stdout, NULL, _IOLBF, 0);
    pid_t parent = getppid();

    avr = avr_make_mcu_by_name("atmega328p");
    if (!avr) { fprintf(stderr, "no atmega328p in this libsimavr\n"); return 1; }
    avr_init(avr);
    avr->frequency = 16000000;
    if (load_hex(argv[1]) != 0) { fprintf(stderr, "cannot read %s\n", argv[1]); return 1; }
    avr->pc = 0;

    int nwatch = argc - 2;
    struct watch *watches = calloc(nwatch, sizeof *watches);
    for (int i = 0; i < nwatch; i++) {
        char port; int bit;
        watches[i].pin = atoi(argv[i + 2]);
        if (pin_port(watches[i].pin, &port, &bit) != 0) {
            fprintf(stderr, "pin %s is not an Uno digital pin 0-13\n", argv[i + 2]);
            return 2;
        }
        avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(port), bit),
                                pin_changed, &watches[i]);
    }

    uart_pty_init(avr, &uart_pty);
    uart_pty_connect(&uart_pty, '0');
    /* Hold the slave open (raw) ourselves; we never read it, the test's client does. */
    int slave = open(uart_pty.pty.slavename, O_RDWR | O_NOCTTY);
    if (slave < 0) { perror("open pty slave"); return 1; }
    struct termios tio;
    if (tcgetattr(slave, &tio) == 0) { cfmakeraw(&tio); tcsetattr(slave, TCSANOW, &tio); }
    /* uart_pty prints its own banner without a newline: start a fresh line. */
    printf("\nPTY %s\n", uart_pty.pty.slavename);

    signal(SIGTERM, on_signal);
    signal(SIGINT, on_signal);
    unsigned long iterations = 0;
    avr_cycle_count_t next_tick = 320000;   /* 20 ms at 16 MHz */
    while (!stop_requested) {
        int state = avr_run(avr);
        if (avr->cycle >= next_tick) {
            printf("T %llu\n", (unsigned long long)avr->cycle);
            next_tick += 320000;
        }
        if (state == cpu_Done || state == cpu_Crashed) {
            fprintf(stderr, "simulated CPU stopped (state %d)\n", state);
            break;
        }
        if ((++iterations & 0xFFFFF) == 0 && getppid() != parent) break;
    }
    fflush(stdout);
    _exit(0);
}
