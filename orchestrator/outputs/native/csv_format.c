/* Rows of float64 as CSV text, each value written exactly as Python's repr(float) writes it.
 *
 * The digits are Ryu's (Ulf Adams, PLDI 2018; ryu/, Boost Software License 1.0, vendored unchanged
 * from github.com/ulfjack/ryu at e3e090c): the shortest decimal that reads back as the same double,
 * the nearest of them to it, which is also what Python's repr chooses (David Gay's dtoa, mode 0).
 * The layout is repr's (Python/pystrtod.c, format_float_short with 'r'): positional when the decimal
 * point falls within -4 < decpt <= 16, with ".0" after an integer; otherwise d.ddde[+-]XX with at
 * least two exponent digits; "nan", "inf", "-inf", "0.0" and "-0.0" as they are.
 *
 * Ryu takes about 30 ns a double where repr takes 600 (tests/orchestrator/test_csv_format.py checks the
 * bytes against repr on millions of doubles; benchmarks/cosim_speed.py times both).
 */
#include "ryu/d2s.c"

#define OUT_MAX 26   /* the longest value: "-2.2250738585072014e-308" is 24 characters, and a separator */

static int put_value(double f, char *out) {
    const uint64_t bits = double_to_bits(f);
    const bool sign = (bits >> 63) != 0;
    const uint64_t mantissa = bits & ((1ull << DOUBLE_MANTISSA_BITS) - 1);
    const uint32_t exponent = (uint32_t) ((bits >> DOUBLE_MANTISSA_BITS) & ((1u << DOUBLE_EXPONENT_BITS) - 1));
    char *p = out;
    if (exponent == ((1u << DOUBLE_EXPONENT_BITS) - 1u)) {
        if (mantissa) { memcpy(p, "nan", 3); return 3; }
        if (sign) *p++ = '-';
        memcpy(p, "inf", 3);
        return (int) (p - out) + 3;
    }
    if (sign) *p++ = '-';
    if (exponent == 0 && mantissa == 0) { memcpy(p, "0.0", 3); return (int) (p - out) + 3; }

    floating_decimal_64 v;
    if (!d2d_small_int(mantissa, exponent, &v)) v = d2d(mantissa, exponent);
    uint64_t m = v.mantissa;
    int32_t e = v.exponent;
    while (m % 10 == 0) { m /= 10; e++; }      /* digits without trailing zeros */
    char digits[20];
    int n = 0;
    for (uint64_t q = m; q; q /= 10) digits[n++] = (char) ('0' + q % 10);
    for (int i = 0; i < n / 2; i++) { char c = digits[i]; digits[i] = digits[n - 1 - i]; digits[n - 1 - i] = c; }
    const int decpt = n + e;                   /* value = 0.digits x 10^decpt */

    if (decpt <= -4 || decpt > 16) {
        *p++ = digits[0];
        if (n > 1) { *p++ = '.'; memcpy(p, digits + 1, n - 1); p += n - 1; }
        int x = decpt - 1;
        *p++ = 'e';
        *p++ = x < 0 ? '-' : '+';
        if (x < 0) x = -x;
        if (x >= 100) { *p++ = (char) ('0' + x / 100); x %= 100; }
        *p++ = (char) ('0' + x / 10);
        *p++ = (char) ('0' + x % 10);
    } else if (decpt <= 0) {
        *p++ = '0'; *p++ = '.';
        for (int i = 0; i < -decpt; i++) *p++ = '0';
        memcpy(p, digits, n); p += n;
    } else if (decpt < n) {
        memcpy(p, digits, decpt); p += decpt;
        *p++ = '.';
        memcpy(p, digits + decpt, n - decpt); p += n - decpt;
    } else {
        memcpy(p, digits, n); p += n;
        for (int i = n; i < decpt; i++) *p++ = '0';
        *p++ = '.'; *p++ = '0';
    }
    return (int) (p - out);
}

/* Bytes needed at most for rows x cols values as CSV. */
size_t csv_capacity(size_t rows, size_t cols) { return rows * cols * OUT_MAX; }

/* rows x cols doubles (row by row) as CSV lines into out (csv_capacity bytes); returns the bytes written. */
size_t csv_rows(const double *values, size_t rows, size_t cols, char *out) {
    char *p = out;
    for (size_t i = 0; i < rows; i++) {
        for (size_t j = 0; j < cols; j++) {
            p += put_value(values[i * cols + j], p);
            *p++ = ',';
        }
        p[-1] = '\n';
    }
    return (size_t) (p - out);
}
