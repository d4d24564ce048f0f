/*
 * A user-space stand-in for comedilib (the calls the comedi backend makes, with the
 * signatures of comedilib.h), whose "board" is a simulated plant: the thesis's virtual
 * COMEDI board of chapter 7, for tests without hardware.
 *
 * The board looks like a Sensoray 626: subdevice 0 analog input (16 ch, 16 bit, +-10 V),
 * 1 analog output (4 ch, 14 bit, +-10 V), 2 digital I/O (48 ch), 3 counter (6 ch,
 * 24 bit). Codes live in arrays; reading counter channel `stub_clock_channel` first calls
 * the step callback (when set): the plant advances one period with the DAC codes held
 * and refreshes the ADC and counter codes, so each read cycle of the bridge is one
 * sample. stub_* functions configure the stub and inject faults; they are not comedilib's.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef unsigned int lsampl_t;
typedef struct { double min; double max; unsigned int unit; } comedi_range;
typedef struct comedi_t_struct { int fd; } comedi_t;

enum { SUBD_AI = 1, SUBD_AO = 2, SUBD_DIO = 5, SUBD_COUNTER = 6 };
static const int subdevice_types[4] = {SUBD_AI, SUBD_AO, SUBD_DIO, SUBD_COUNTER};
static int subdevice_channels[4] = {16, 4, 48, 6};
static const int default_channels[4] = {16, 4, 48, 6};
static const lsampl_t subdevice_maxdata[4] = {65535, 16383, 1, 16777215};
static comedi_range volts = {-10.0, 10.0, 0};
static comedi_range no_range = {0.0, 1.0, 0};

static char board_name[64] = "s626";
static int missing_type = 0;          /* a subdevice type this board lacks */
static int open_errno = 0;            /* errno comedi_open fails with (0: succeeds) */
static int fail_read_after = -1, fail_write_after = -1;   /* -1: never */
static int last_errno = 0;
static comedi_t handle;

lsampl_t stub_ai[16], stub_ao[4], stub_counter[6];
unsigned stub_dio[48];
unsigned stub_clock_channel = 5;
long stub_reads = 0, stub_writes = 0, stub_dio_writes = 0;
typedef void (*step_callback)(void);
static step_callback step = NULL;

void stub_reset(void) {
  strcpy(board_name, "s626");
  missing_type = 0; open_errno = 0; fail_read_after = fail_write_after = -1;
  memset(stub_ai, 0, sizeof stub_ai); memset(stub_ao, 0, sizeof stub_ao);
  memset(stub_counter, 0, sizeof stub_counter); memset(stub_dio, 0, sizeof stub_dio);
  stub_reads = stub_writes = stub_dio_writes = 0; step = NULL;
  memcpy(subdevice_channels, default_channels, sizeof subdevice_channels);
}
void stub_set_n_channels(int type, int n) {
  for (int s = 0; s < 4; ++s) if (subdevice_types[s] == type) subdevice_channels[s] = n;
}
void stub_set_board_name(const char *name) { strncpy(board_name, name, sizeof board_name - 1); }
void stub_remove_subdevice(int type) { missing_type = type; }
void stub_fail_open(int err) { open_errno = err; }
void stub_fail_reads_after(int n) { fail_read_after = n; }
void stub_fail_writes_after(int n) { fail_write_after = n; }
void stub_set_step_callback(step_callback callback) { step = callback; }

static int valid(comedi_t *it, unsigned subd, unsigned chan) {
  if (it != &handle || subd > 3 || subdevice_types[subd] == missing_type
      || chan >= (unsigned)subdevice_channels[subd]) { last_errno = EINVAL; return 0; }
  return 1;
}

comedi_t *comedi_open(const char *filename) {
  struct stat st;
  if (stat(filename, &st) != 0) { last_errno = errno; return NULL; }
  if (open_errno) { last_errno = open_errno; errno = open_errno; return NULL; }
  return &handle;
}
int comedi_close(comedi_t *it) { return it == &handle ? 0 : -1; }
const char *comedi_get_board_name(comedi_t *it) { return it == &handle ? board_name : NULL; }
int comedi_find_subdevice_by_type(comedi_t *it, int type, unsigned start) {
  for (unsigned s = start; s < 4; ++s)
    if (subdevice_types[s] == type && type != missing_type) return (int)s;
  last_errno = ENODEV;
  return -1;
}
int comedi_get_n_channels(comedi_t *it, unsigned subd) {
  return valid(it, subd, 0) ? subdevice_channels[subd] : -1;
}
lsampl_t comedi_get_maxdata(comedi_t *it, unsigned subd, unsigned chan) {
  return valid(it, subd, chan) ? subdevice_maxdata[subd] : 0;
}
comedi_range *comedi_get_range(comedi_t *it, unsigned subd, unsigned chan, unsigned range) {
  if (!valid(it, subd, chan) || range != 0) return NULL;
  return (subdevice_types[subd] == SUBD_AI || subdevice_types[subd] == SUBD_AO) ? &volts
                                                                                : &no_range;
}
/* comedilib's linear conversions (comedi_to_phys / comedi_from_phys). */
double comedi_to_phys(lsampl_t data, const comedi_range *rng, lsampl_t maxdata) {
  if (!rng || !maxdata) return NAN;
  return rng->min + (rng->max - rng->min) * (double)data / (double)maxdata;
}
lsampl_t comedi_from_phys(double data, const comedi_range *rng, lsampl_t maxdata) {
  double code;
  if (!rng || !maxdata) return 0;
  code = floor((data - rng->min) / (rng->max - rng->min) * maxdata + 0.5);
  if (code < 0) code = 0;
  if (code > maxdata) code = maxdata;
  return (lsampl_t)code;
}
int comedi_data_read(comedi_t *it, unsigned subd, unsigned chan, unsigned range,
                     unsigned aref, lsampl_t *data) {
  if (!valid(it, subd, chan)) return -1;
  if (fail_read_after >= 0 && stub_reads >= fail_read_after) { last_errno = EIO; return -1; }
  ++stub_reads;
  switch (subdevice_types[subd]) {
    case SUBD_AI: *data = stub_ai[chan]; return 1;
    case SUBD_COUNTER:
      if (chan == stub_clock_channel && step) step();
      *data = stub_counter[chan]; return 1;
    case SUBD_DIO: *data = stub_dio[chan]; return 1;
    default: last_errno = EINVAL; return -1;
  }
}
int comedi_data_write(comedi_t *it, unsigned subd, unsigned chan, unsigned range,
                      unsigned aref, lsampl_t data) {
  if (!valid(it, subd, chan) || subdevice_types[subd] != SUBD_AO) return -1;
  if (fail_write_after >= 0 && stub_writes >= fail_write_after) { last_errno = EIO; return -1; }
  ++stub_writes;
  stub_ao[chan] = data > subdevice_maxdata[subd] ? subdevice_maxdata[subd] : data;
  return 1;
}
int comedi_dio_config(comedi_t *it, unsigned subd, unsigned chan, unsigned direction) {
  return valid(it, subd, chan) ? 1 : -1;
}
int comedi_dio_write(comedi_t *it, unsigned subd, unsigned chan, unsigned bit) {
  if (!valid(it, subd, chan)) return -1;
  if (fail_write_after >= 0 && stub_writes >= fail_write_after) { last_errno = EIO; return -1; }
  stub_dio[chan] = bit ? 1 : 0;
  ++stub_dio_writes;
  return 1;
}
int comedi_errno(void) { return last_errno; }
const char *comedi_strerror(int err) { return strerror(err); }
