/* app.h: the black box application, above the HAL and the protocol.
 * Each HAL's entry point calls app_init() once, then app_poll() forever
 * (the POSIX build stops when its input closes). */
#ifndef APP_H
#define APP_H

#include <stdbool.h>
#include <stdint.h>

void app_init(void);
/* Feeds every received byte to the parser, answers complete blocks, then
 * idles until the next interrupt (or input). */
void app_poll(void);
/* The byte that ends each block sent (PROTO_TERMINATOR by default; the
 * native build uses '\n' on pipes so that it composes with line tools). */
void app_set_terminator(uint8_t terminator);
/* Pad every CTRL to 512 bytes with 'A' after its terminator (off unless
 * built with -DAPP_PAD_TO_512=1). */
void app_set_padding(bool pad_to_512);

#ifdef INPROC_APP_NAME
#include "control/law.h"
/* In-process builds only (hal/inproc/inproc.h, inproc_law_step): one valid
 * DATA's work without its text, on the fields as the parser converts them
 * (data[PROTO_DATA_*]): the law's reply and acceptance, and the counts and
 * actuators a valid DATA updates, as app_on_data does. */
void app_law_step(const float *data, law_ctrl *out);
#endif

#endif
