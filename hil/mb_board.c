/* mb_board.c: builds the emulated board and runs it. */
#include "mb_board.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_timer.h"
#include "avr_twi.h"
#include "avr_uart.h"
#include "mb_elfcheck.h"
#include "sim_elf.h"
#include "sim_hex.h"

#define MB_VCD_FLUSH_US 100u

static int mb_log_level = LOG_ERROR;

/* simavr's messages go to stderr: stdout may be the lockstep channel. */
static void mb_logger(avr_t *avr, const int level, const char *fmt, va_list ap)
{
    (void)avr;
    if (level > mb_log_level)
        return;
    vfprintf(stderr, fmt, ap);
}

/* Idle sleep: nothing to wait for in emulated time; the core has already
 * advanced its clock to the next timer event. */
static void mb_sleep_fast_forward(avr_t *avr, avr_cycle_count_t how_long)
{
    (void)avr;
    (void)how_long;
}

static bool mb_load_hex(avr_t *avr, const char *path, bool is_boot,
                        char *err, size_t errlen)
{
    ihex_chunk_p chunks = NULL;
    int n = read_ihex_chunks(path, &chunks);
    if (n <= 0) {
        snprintf(err, errlen, "cannot read Intel hex file %s", path);
        return false;
    }
    uint32_t lowest = UINT32_MAX;
    for (int i = 0; i < n; i++) {
        if (chunks[i].baseaddr + chunks[i].size > avr->flashend + 1u) {
            snprintf(err, errlen, "%s: %u bytes at 0x%x do not fit the %s's %u-byte flash",
                     path, chunks[i].size, chunks[i].baseaddr, avr->mmcu,
                     avr->flashend + 1u);
            free_ihex_chunks(chunks);
            return false;
        }
        avr_loadcode(avr, chunks[i].data, chunks[i].size, chunks[i].baseaddr);
        if (chunks[i].baseaddr < lowest)
            lowest = chunks[i].baseaddr;
    }
    free_ihex_chunks(chunks);
    if (is_boot) {
        /* BOOTRST programmed: the reset vector is the bootloader's base. */
        avr->reset_pc = lowest;
        avr->pc = lowest;
    }
    return true;
}

/* SRAM is painted before the firmware starts; what the stack never reached
 * keeps the paint (crt0 only writes .data and .bss). */
#define MB_STACK_PAINT 0xA5u

static void mb_paint_sram(avr_t *avr)
{
    for (uint32_t a = avr->ioend + 1u; a <= avr->ramend; a++)
        avr->data[a] = MB_STACK_PAINT;
}

static bool mb_load_elf(avr_t *avr, const char *path, char *err, size_t errlen)
{
    static elf_firmware_t fw; /* large; loaded once per process */
    memset(&fw, 0, sizeof fw);
    /* simavr segfaults on a native ELF: refuse what is not an AVR image. */
    if (!mb_elf_check_avr(path, err, errlen))
        return false;
    if (elf_read_firmware(path, &fw) != 0 || fw.flashsize == 0) {
        snprintf(err, errlen, "cannot load ELF %s (missing, not an AVR image, or empty)", path);
        return false;
    }
    if (fw.flashbase + fw.flashsize > avr->flashend + 1u) {
        snprintf(err, errlen, "%s: %u bytes of code do not fit the %s's %u-byte flash",
                 path, fw.flashsize, avr->mmcu, avr->flashend + 1u);
        return false;
    }
    uint32_t freq = avr->frequency;
    fw.frequency = freq;
    avr_load_firmware(avr, &fw);
    avr->frequency = freq; /* the ELF carries no AVR_MCU section: ours wins */
    return true;
}

static void mb_on_reset(avr_io_t *io)
{
    mb_reset_watch *w = (mb_reset_watch *)io;
    w->pending = true;
    w->count++;
}

static void mb_add_vcd_pin(mb_board *b, char port, int pin, const char *name)
{
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(b->avr, AVR_IOCTL_IOPORT_GETIRQ(port), pin),
                       1, name);
}

static bool mb_vcd_start(mb_board *b, char *err, size_t errlen)
{
    avr_t *avr = b->avr;
    if (avr_vcd_init(avr, b->cfg.vcd, &b->vcd, MB_VCD_FLUSH_US) != 0) {
        snprintf(err, errlen, "cannot open VCD file %s", b->cfg.vcd);
        return false;
    }
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                       8, "uart0_rx");
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                       8, "uart0_tx");
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
                       32, "twi_master_msg");
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT),
                       32, "twi_slave_msg");
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_STATUS),
                       8, "twi_status");
    mb_add_vcd_pin(b, 'B', 0, "servo0_PB0");
    mb_add_vcd_pin(b, 'B', 1, "servo1_PB1");
    mb_add_vcd_pin(b, 'B', 2, "servo2_PB2");
    mb_add_vcd_pin(b, 'B', 4, "servo3_PB4");
    mb_add_vcd_pin(b, 'B', 3, "coil_x_OC2A_PB3");
    mb_add_vcd_pin(b, 'D', 3, "coil_z_OC2B_PD3");
    mb_add_vcd_pin(b, 'D', 4, "coil_x_dir_PD4");
    mb_add_vcd_pin(b, 'D', 7, "coil_z_dir_PD7");
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('2'), TIMER_IRQ_OUT_PWM0),
                       8, "coil_x_OCR2A");
    avr_vcd_add_signal(&b->vcd, avr_io_getirq(avr, AVR_IOCTL_TIMER_GETIRQ('2'), TIMER_IRQ_OUT_PWM1),
                       8, "coil_z_OCR2B");
    avr_vcd_start(&b->vcd);
    b->vcd_on = true;
    return true;
}

static bool mb_load_images(mb_board *b, char *err, size_t errlen)
{
    const mb_config *c = &b->cfg;
    if (!c->elf && !c->hex && !c->boot) {
        snprintf(err, errlen, "nothing to run: give --elf FILE, --hex FILE or --boot FILE");
        return false;
    }
    if (c->elf && !mb_load_elf(b->avr, c->elf, err, errlen))
        return false;
    if (c->hex && !mb_load_hex(b->avr, c->hex, false, err, errlen))
        return false;
    if (c->boot && !mb_load_hex(b->avr, c->boot, true, err, errlen))
        return false;
    return true;
}

bool mb_board_open(mb_board *b, const mb_config *cfg, char *err, size_t errlen)
{
    memset(b, 0, sizeof *b);
    b->cfg = *cfg;
    avr_global_logger_set(mb_logger);
    b->avr = avr_make_mcu_by_name(cfg->mcu);
    if (!b->avr) {
        snprintf(err, errlen, "unknown MCU '%s' (try atmega328p or atmega168)", cfg->mcu);
        return false;
    }
    avr_t *avr = b->avr;
    avr_init(avr);
    avr->log = LOG_ERROR;
    avr->frequency = cfg->freq;
    /* avr_init sized the longest sleep step for its default clock; without
     * this, idle sleep advances two cycles a step (emulation at ~1x). */
    avr->run_cycle_limit = cfg->freq / 10u;
    avr->sleep = mb_sleep_fast_forward;
    /* simavr polls a low INT0/INT1 pin every cycle in the default "strict"
     * level mode, even with the interrupt masked: PD3 (OC2B, coil Z) sits
     * low, so idle sleep would advance one cycle at a time. Edge-raised
     * level interrupts are enough for a firmware that never enables them. */
    avr_extint_set_strict_lvl_trig(avr, 0, 0);
    avr_extint_set_strict_lvl_trig(avr, 1, 0);
    if (!mb_load_images(b, err, errlen))
        return false;
    mb_paint_sram(b->avr);

    b->watch.io.kind = "moonbox-reset";
    b->watch.io.reset = mb_on_reset;
    avr_register_io(avr, &b->watch.io);

    mb_uart_attach(&b->uart, avr, cfg->terminator);
    if (!b->uart.port) {
        snprintf(err, errlen, "%s has no UART0 in simavr", cfg->mcu);
        return false;
    }
    if (!mb_twi_attach(&b->twi, avr, !cfg->raw_twi, !cfg->raw_twi)) {
        snprintf(err, errlen, "%s has no TWI in simavr", cfg->mcu);
        return false;
    }
    mb_itg3200_init(&b->gyro, avr, MB_ITG3200_ADDR);
    mb_i2c_attach(&b->gyro.bus, avr);
    mb_lis331hh_init(&b->accel, avr, MB_LIS331HH_ADDR);
    mb_i2c_attach(&b->accel.bus, avr);
    mb_hmc5883l_init(&b->mag, avr, MB_HMC5883L_ADDR);
    mb_i2c_attach(&b->mag.bus, avr);
    mb_acts_attach(&b->acts, avr);
    if (cfg->vcd && !mb_vcd_start(b, err, errlen))
        return false;
    return true;
}

void mb_board_close(mb_board *b)
{
    if (b->vcd_on) {
        avr_vcd_stop(&b->vcd);
        avr_vcd_close(&b->vcd);
        b->vcd_on = false;
    }
}

static void mb_rearm_after_reset(mb_board *b)
{
    if (!b->watch.pending)
        return;
    b->watch.pending = false;
    mb_uart_after_reset(&b->uart);
}

void mb_board_reset(mb_board *b)
{
    avr_reset(b->avr);
    /* An external reset: MCUSR.EXTRF (bit 1) set, as the DTR line does. */
    b->avr->data[0x54] = (uint8_t)(b->avr->data[0x54] | 0x02u);
    mb_rearm_after_reset(b);
}

static avr_cycle_count_t mb_deadline(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)avr;
    (void)when;
    (void)param;
    return 0; /* exists only so that idle sleep stops here */
}

uint32_t mb_board_untouched_from(const mb_board *b, uint32_t from)
{
    const avr_t *avr = b->avr;
    uint32_t a = from < avr->ioend + 1u ? avr->ioend + 1u : from;
    while (a <= avr->ramend && avr->data[a] == MB_STACK_PAINT)
        a++;
    return a - from;
}

bool mb_board_alive(const mb_board *b)
{
    return b->avr->state != cpu_Done && b->avr->state != cpu_Crashed;
}

bool mb_board_run(mb_board *b, uint64_t until, mb_stop_fn stop, void *ctx)
{
    avr_t *avr = b->avr;
    avr_cycle_timer_cancel(avr, mb_deadline, b);
    if (until > avr->cycle)
        avr_cycle_timer_register(avr, until - avr->cycle, mb_deadline, b);
    while (avr->cycle < until) {
        int state = avr_run(avr);
        mb_rearm_after_reset(b);
        if (state == cpu_Done || state == cpu_Crashed)
            return false;
        if (stop && stop(b, ctx))
            break;
    }
    return true;
}

const char *mb_board_state_name(const mb_board *b)
{
    switch (b->avr->state) {
    case cpu_Running: return "running";
    case cpu_Sleeping: return "sleeping";
    case cpu_Done: return "stopped";   /* e.g. sleep with interrupts off */
    case cpu_Crashed: return "crashed";
    default: return "other";
    }
}
