/* proto_slow.c: the parser again, every byte through the number grammar
 * (PROTO_WITH_FAST_PATH 0) and under other names, so that one test binary
 * holds both and test_proto_fast.c can compare them byte by byte. */
#define PROTO_WITH_FAST_PATH 0
#define proto_init_parser slow_init_parser
#define proto_set_data_fields slow_set_data_fields
#define proto_feed slow_feed
#define proto_write_ctrl slow_write_ctrl
#define proto_write_fields slow_write_fields
#define proto_skip_block slow_skip_block
#define proto_feed_run slow_feed_run
#include "proto/proto.c"
