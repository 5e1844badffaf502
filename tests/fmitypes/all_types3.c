/* "AllTypes3": an FMI 3.0 co-simulation FMU with a parameter, an input and an output of every scalar type:
 * Float32, Float64, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Boolean, Enumeration (read and
 * written with the Int64 functions), String and Binary, plus a Float64 array output.
 *
 * Value references (see AllTypes3.xml): 100 + k parameter p_<T>, 200 + k input u_<T>, 300 + k output y_<T>, with
 * k the type's index below; 400 the output y_array (Float64[3]). Each fmi3Get<T>/fmi3Set<T> accepts only the
 * value references of its own type (anything else is an Error naming the reference), so an importer that reads a
 * Float32 with fmi3GetFloat64 or a UInt64 with fmi3GetInt32 fails at once.
 *
 * Outputs, computed at the end of initialization and of every step, in the variable's own type (C arithmetic):
 *   y_<T> = p_<T> + u_<T> (numbers), y_Boolean = p_Boolean != u_Boolean, y_String and y_Binary = p followed by u,
 *   y_array = (u_Float64, 2 u_Float64, 3 u_Float64). */
#include <stdint.h>
#include <stdbool.h>
#include <stddef.h>

#define TOKEN "{a11-7ype5-0000-4000-8000-000000000003}"

enum { K_F32, K_F64, K_I8, K_U8, K_I16, K_U16, K_I32, K_U32, K_I64, K_U64, K_BOOL, K_ENUM, K_STR, K_BIN };
#define VR_ARRAY 400
#define NBUF ((size_t)256)

typedef struct {
    /* [0] parameter, [1] input, [2] output */
    float f32[3]; double f64[3]; int8_t i8[3]; uint8_t u8[3]; int16_t i16[3]; uint16_t u16[3];
    int32_t i32[3]; uint32_t u32[3]; int64_t i64[3]; uint64_t u64[3]; bool b[3]; int64_t e[3];
    char s[3][NBUF];
    unsigned char bin[3][NBUF]; size_t nbin[3];
} Model;

#include "fmi3_base.h"

static void model_reset(Model *m) {
    memset(m, 0, sizeof *m);
    m->f32[0] = 1.5f; m->f64[0] = 2.5; m->i8[0] = -100; m->u8[0] = 200; m->i16[0] = -30000; m->u16[0] = 60000;
    m->i32[0] = -2000000000; m->u32[0] = 3000000000u; m->i64[0] = -9000000000000000000LL;
    m->u64[0] = 18000000000000000000ULL; m->b[0] = true; m->e[0] = 2;
    strcpy(m->s[0], "ab");
    m->bin[0][0] = 0x0a; m->bin[0][1] = 0x0b; m->nbin[0] = 2;
}

static void update(Model *m) {
    m->f32[2] = m->f32[0] + m->f32[1]; m->f64[2] = m->f64[0] + m->f64[1];
    m->i8[2] = (int8_t)(m->i8[0] + m->i8[1]); m->u8[2] = (uint8_t)(m->u8[0] + m->u8[1]);
    m->i16[2] = (int16_t)(m->i16[0] + m->i16[1]); m->u16[2] = (uint16_t)(m->u16[0] + m->u16[1]);
    m->i32[2] = (int32_t)((int64_t)m->i32[0] + m->i32[1]); m->u32[2] = m->u32[0] + m->u32[1];
    m->i64[2] = (int64_t)((uint64_t)m->i64[0] + (uint64_t)m->i64[1]); m->u64[2] = m->u64[0] + m->u64[1];
    m->b[2] = m->b[0] != m->b[1]; m->e[2] = m->e[0] + m->e[1];
    snprintf(m->s[2], NBUF, "%.127s%.127s", m->s[0], m->s[1]);
    size_t n0 = m->nbin[0], n1 = m->nbin[1] < NBUF - n0 ? m->nbin[1] : NBUF - n0;
    memcpy(m->bin[2], m->bin[0], n0); memcpy(m->bin[2] + n0, m->bin[1], n1); m->nbin[2] = n0 + n1;
}

/* the slot (0 parameter, 1 input, 2 output) of value reference vr if it is of type k (or k2), else -1 */
static int slot(fmi3ValueReference vr, unsigned k, unsigned k2) {
    unsigned role = vr / 100, t = vr % 100;
    if (role < 1 || role > 3 || (t != k && t != k2)) return -1;
    return (int)role - 1;
}

/* whether slot s may be set now (parameters before the end of initialization, inputs always) */
static int settable(Instance *c, int s, fmi3ValueReference vr, const char *fn) {
    if (s == 2) { msg(c, fmi3Error, "%s: value reference %u is an output and cannot be set", fn, vr); return 0; }
    if (s == 0 && c->phase != PH_INSTANTIATED && c->phase != PH_INIT) {
        msg(c, fmi3Error, "%s: parameter %u can only be set before fmi3ExitInitializationMode", fn, vr);
        return 0;
    }
    return 1;
}

/* fmi3Get<T>/fmi3Set<T> over the value references of type K (and K2, held in FIELD2: Int64 and Enumeration share
 * the Int64 functions) */
#define GETSET(T, CT, FIELD, K, FIELD2, K2)                                                                        \
fmi3Status fmi3Get##T(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, CT v[], size_t nv) {            \
    Instance *c = (Instance *)inst;                                                                               \
    if (nv != n) return bad(c, "fmi3Get" #T ": nValues != nValueReferences (%u)", (unsigned)n);                 \
    for (size_t k = 0; k < n; k++) {                                                                              \
        int s = slot(vr[k], K, K2);                                                                               \
        if (s < 0) return bad(c, "fmi3Get" #T ": value reference %u is not a " #T " variable", vr[k]);         \
        v[k] = vr[k] % 100 == K ? c->m.FIELD[s] : c->m.FIELD2[s];                                                \
    }                                                                                                             \
    return fmi3OK;                                                                                                \
}                                                                                                                 \
fmi3Status fmi3Set##T(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const CT v[], size_t nv) {      \
    Instance *c = (Instance *)inst;                                                                               \
    if (nv != n) return bad(c, "fmi3Set" #T ": nValues != nValueReferences (%u)", (unsigned)n);                 \
    for (size_t k = 0; k < n; k++) {                                                                              \
        int s = slot(vr[k], K, K2);                                                                               \
        if (s < 0) return bad(c, "fmi3Set" #T ": value reference %u is not a " #T " variable", vr[k]);         \
        if (!settable(c, s, vr[k], "fmi3Set" #T)) return fmi3Error;                                              \
        if (vr[k] % 100 == K) c->m.FIELD[s] = v[k]; else c->m.FIELD2[s] = v[k];                                   \
    }                                                                                                             \
    return fmi3OK;                                                                                                \
}

GETSET(Float32, fmi3Float32, f32, K_F32, f32, K_F32)
GETSET(Int8, fmi3Int8, i8, K_I8, i8, K_I8)
GETSET(UInt8, fmi3UInt8, u8, K_U8, u8, K_U8)
GETSET(Int16, fmi3Int16, i16, K_I16, i16, K_I16)
GETSET(UInt16, fmi3UInt16, u16, K_U16, u16, K_U16)
GETSET(Int32, fmi3Int32, i32, K_I32, i32, K_I32)
GETSET(UInt32, fmi3UInt32, u32, K_U32, u32, K_U32)
GETSET(Int64, fmi3Int64, i64, K_I64, e, K_ENUM)
GETSET(UInt64, fmi3UInt64, u64, K_U64, u64, K_U64)
GETSET(Boolean, fmi3Boolean, b, K_BOOL, b, K_BOOL)

/* Float64: the scalars and the array y_array (3 values) */
fmi3Status fmi3GetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Instance *c = (Instance *)inst;
    size_t j = 0;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == VR_ARRAY) {
            if (j + 3 > nv) return bad(c, "fmi3GetFloat64: nValues too small for the array %u", vr[k]);
            for (int a = 1; a <= 3; a++) v[j++] = a * c->m.f64[1];
            continue;
        }
        int s = slot(vr[k], K_F64, K_F64);
        if (s < 0) return bad(c, "fmi3GetFloat64: value reference %u is not a Float64 variable", vr[k]);
        if (j >= nv) return bad(c, "fmi3GetFloat64: nValues too small (%u)", (unsigned)nv);
        v[j++] = c->m.f64[s];
    }
    if (j != nv) return bad(c, "fmi3GetFloat64: nValues is %u, the variables hold fewer", (unsigned)nv);
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    Instance *c = (Instance *)inst;
    if (nv != n) return bad(c, "fmi3SetFloat64: nValues != nValueReferences (%u)", (unsigned)n);
    for (size_t k = 0; k < n; k++) {
        int s = slot(vr[k], K_F64, K_F64);
        if (s < 0) return bad(c, "fmi3SetFloat64: value reference %u is not a settable Float64 variable", vr[k]);
        if (!settable(c, s, vr[k], "fmi3SetFloat64")) return fmi3Error;
        c->m.f64[s] = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    Instance *c = (Instance *)inst;
    if (nv != n) return bad(c, "fmi3GetString: nValues != nValueReferences (%u)", (unsigned)n);
    for (size_t k = 0; k < n; k++) {
        int s = slot(vr[k], K_STR, K_STR);
        if (s < 0) return bad(c, "fmi3GetString: value reference %u is not a String variable", vr[k]);
        v[k] = c->m.s[s];
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv) {
    Instance *c = (Instance *)inst;
    if (nv != n) return bad(c, "fmi3SetString: nValues != nValueReferences (%u)", (unsigned)n);
    for (size_t k = 0; k < n; k++) {
        int s = slot(vr[k], K_STR, K_STR);
        if (s < 0) return bad(c, "fmi3SetString: value reference %u is not a String variable", vr[k]);
        if (!settable(c, s, vr[k], "fmi3SetString")) return fmi3Error;
        if (!v[k]) return bad(c, "fmi3SetString: NULL for value reference %u", vr[k]);
        snprintf(c->m.s[s], NBUF, "%s", v[k]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, size_t sizes[],
                         fmi3Binary v[], size_t nv) {
    Instance *c = (Instance *)inst;
    if (nv != n) return bad(c, "fmi3GetBinary: nValues != nValueReferences (%u)", (unsigned)n);
    for (size_t k = 0; k < n; k++) {
        int s = slot(vr[k], K_BIN, K_BIN);
        if (s < 0) return bad(c, "fmi3GetBinary: value reference %u is not a Binary variable", vr[k]);
        v[k] = c->m.bin[s];
        sizes[k] = c->m.nbin[s];
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance inst, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    Instance *c = (Instance *)inst;
    if (nv != n) return bad(c, "fmi3SetBinary: nValues != nValueReferences (%u)", (unsigned)n);
    for (size_t k = 0; k < n; k++) {
        int s = slot(vr[k], K_BIN, K_BIN);
        if (s < 0) return bad(c, "fmi3SetBinary: value reference %u is not a Binary variable", vr[k]);
        if (!settable(c, s, vr[k], "fmi3SetBinary")) return fmi3Error;
        if (sizes[k] > NBUF / 2) return bad(c, "fmi3SetBinary: value reference %u: at most 128 bytes", vr[k]);
        memcpy(c->m.bin[s], v[k], sizes[k]);
        c->m.nbin[s] = sizes[k];
    }
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Instance *i = (Instance *)c;
    if (i->event_mode_used) { msg(i, fmi3Error, "this FMU has no event mode (hasEventMode is false)"); return fmi3Error; }
    update(&i->m);
    i->phase = PH_STEP;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior, fmi3Boolean *event,
                      fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    Instance *i = (Instance *)c;
    (void)noSetPrior;
    if (i->phase != PH_STEP) { msg(i, fmi3Error, "fmi3DoStep: not in Step Mode"); return fmi3Error; }
    update(&i->m);
    i->time = t + h;
    *event = fmi3False; *terminate = fmi3False; *early = fmi3False; *last = t + h;
    return fmi3OK;
}

#define HAVE_fmi3GetFloat32
#define HAVE_fmi3SetFloat32
#define HAVE_fmi3GetInt8
#define HAVE_fmi3SetInt8
#define HAVE_fmi3GetUInt8
#define HAVE_fmi3SetUInt8
#define HAVE_fmi3GetInt16
#define HAVE_fmi3SetInt16
#define HAVE_fmi3GetUInt16
#define HAVE_fmi3SetUInt16
#define HAVE_fmi3GetUInt32
#define HAVE_fmi3SetUInt32
#define HAVE_fmi3GetInt64
#define HAVE_fmi3SetInt64
#define HAVE_fmi3GetUInt64
#define HAVE_fmi3SetUInt64
#define HAVE_fmi3GetString
#define HAVE_fmi3SetString
#define HAVE_fmi3GetBinary
#define HAVE_fmi3SetBinary
#include "fmi3_unsupported.h"
