//! exp(x) with the bits of glibc's, inlined: the FMU's stall deltas (Eqs. A2, A4, A6) call
//! exp three times per stalled instant, and glibc's call (its wrapper, the PLT, the registers a
//! call clobbers) costs about as much as the function itself. Used by the x86-64-v3 build of the
//! library, which has FMA instructions (`cfg(target_feature = "fma")`, [`super::scalar`]); the
//! build for any x86-64 CPU calls glibc's exp. Both give the same bits (tests/python/test_two_builds.py).
//!
//! The method is glibc's (2.28 and later; from Arm's optimized-routines), in the operation order
//! of its FMA variant, which glibc runs on a CPU with FMA: x = k ln2/128 + r with k = round(128 x/ln2)
//! (by the shift 1.5·2^52), exp(x) = 2^(k/128) · exp(r), 2^(j/128) = H_j (1 + T_j) from a table of 128
//! pairs, exp(r) − 1 by a degree-5 polynomial. Outside 2^-54 ≤ |x| < 512 (and for NaN, ±∞) it
//! calls glibc's exp. The test `exp_is_glibc_exp_bit_for_bit` checks it against glibc's on a CPU with
//! FMA (glibc's own result differs by an ulp here and there on one without).

/// 128/ln 2, rounded.
const INV_LN2_N: f64 = f64::from_bits(0x40671547652b82fe);
/// −ln 2/128 in two parts: the first with 19 trailing zero bits, so that k·hi is exact.
const NEG_LN2_HI_N: f64 = f64::from_bits(0xbf762e42fefa0000);
const NEG_LN2_LO_N: f64 = f64::from_bits(0xbd0cf79abc9e3b3a);
/// 1.5·2^52: z + SHIFT rounds z to an integer, held in the low bits of the sum.
const SHIFT: f64 = f64::from_bits(0x4338000000000000);
/// The coefficients of r², r³, r⁴, r⁵ of glibc's polynomial for exp(r) − 1 on |r| ≤ ln2/256.
const C2: f64 = f64::from_bits(0x3fdffffffffffdbd);
const C3: f64 = f64::from_bits(0x3fc555555555543c);
const C4: f64 = f64::from_bits(0x3fa55555cf172b91);
const C5: f64 = f64::from_bits(0x3f81111167a4d017);

/// For j = 0..127: the bits of T_j = (2^(j/128) − H_j)/H_j rounded, and those of
/// H_j = 2^(j/128) rounded, less j·2^45 (the exponent k/128 adds back). Generated with
/// Python's decimal at 60 digits:
/// `e = Decimal(2) ** (Decimal(j) / 128); h = float(e); t = float((e - Decimal(h)) / Decimal(h))`.
#[rustfmt::skip]
static TABLE: [u64; 256] = [
    0x0000000000000000, 0x3ff0000000000000, // k = 0
    0x3c9b3b4f1a88bf6e, 0x3feff63da9fb3335, // k = 1
    0xbc7160139cd8dc5d, 0x3fefec9a3e778061, // k = 2
    0xbc905e7a108766d1, 0x3fefe315e86e7f85, // k = 3
    0x3c8cd2523567f613, 0x3fefd9b0d3158574, // k = 4
    0xbc8bce8023f98efa, 0x3fefd06b29ddf6de, // k = 5
    0x3c60f74e61e6c861, 0x3fefc74518759bc8, // k = 6
    0x3c90a3e45b33d399, 0x3fefbe3ecac6f383, // k = 7
    0x3c979aa65d837b6d, 0x3fefb5586cf9890f, // k = 8
    0x3c8eb51a92fdeffc, 0x3fefac922b7247f7, // k = 9
    0x3c3ebe3d702f9cd1, 0x3fefa3ec32d3d1a2, // k = 10
    0xbc6a033489906e0b, 0x3fef9b66affed31b, // k = 11
    0xbc9556522a2fbd0e, 0x3fef9301d0125b51, // k = 12
    0xbc5080ef8c4eea55, 0x3fef8abdc06c31cc, // k = 13
    0xbc91c923b9d5f416, 0x3fef829aaea92de0, // k = 14
    0x3c80d3e3e95c55af, 0x3fef7a98c8a58e51, // k = 15
    0xbc801b15eaa59348, 0x3fef72b83c7d517b, // k = 16
    0xbc8f1ff055de323d, 0x3fef6af9388c8dea, // k = 17
    0x3c8b898c3f1353bf, 0x3fef635beb6fcb75, // k = 18
    0xbc96d99c7611eb26, 0x3fef5be084045cd4, // k = 19
    0x3c9aecf73e3a2f60, 0x3fef54873168b9aa, // k = 20
    0xbc8fe782cb86389d, 0x3fef4d5022fcd91d, // k = 21
    0x3c8a6f4144a6c38d, 0x3fef463b88628cd6, // k = 22
    0x3c807a05b0e4047d, 0x3fef3f49917ddc96, // k = 23
    0x3c968efde3a8a894, 0x3fef387a6e756238, // k = 24
    0x3c875e18f274487d, 0x3fef31ce4fb2a63f, // k = 25
    0x3c80472b981fe7f2, 0x3fef2b4565e27cdd, // k = 26
    0xbc96b87b3f71085e, 0x3fef24dfe1f56381, // k = 27
    0x3c82f7e16d09ab31, 0x3fef1e9df51fdee1, // k = 28
    0xbc3d219b1a6fbffa, 0x3fef187fd0dad990, // k = 29
    0x3c8b3782720c0ab4, 0x3fef1285a6e4030b, // k = 30
    0x3c6e149289cecb8f, 0x3fef0cafa93e2f56, // k = 31
    0x3c834d754db0abb6, 0x3fef06fe0a31b715, // k = 32
    0x3c864201e2ac744c, 0x3fef0170fc4cd831, // k = 33
    0x3c8fdd395dd3f84a, 0x3feefc08b26416ff, // k = 34
    0xbc86a3803b8e5b04, 0x3feef6c55f929ff1, // k = 35
    0xbc924aedcc4b5068, 0x3feef1a7373aa9cb, // k = 36
    0xbc9907f81b512d8e, 0x3feeecae6d05d866, // k = 37
    0xbc71d1e83e9436d2, 0x3feee7db34e59ff7, // k = 38
    0xbc991919b3ce1b15, 0x3feee32dc313a8e5, // k = 39
    0x3c859f48a72a4c6d, 0x3feedea64c123422, // k = 40
    0xbc9312607a28698a, 0x3feeda4504ac801c, // k = 41
    0xbc58a78f4817895b, 0x3feed60a21f72e2a, // k = 42
    0xbc7c2c9b67499a1b, 0x3feed1f5d950a897, // k = 43
    0x3c4363ed60c2ac11, 0x3feece086061892d, // k = 44
    0x3c9666093b0664ef, 0x3feeca41ed1d0057, // k = 45
    0x3c6ecce1daa10379, 0x3feec6a2b5c13cd0, // k = 46
    0x3c93ff8e3f0f1230, 0x3feec32af0d7d3de, // k = 47
    0x3c7690cebb7aafb0, 0x3feebfdad5362a27, // k = 48
    0x3c931dbdeb54e077, 0x3feebcb299fddd0d, // k = 49
    0xbc8f94340071a38e, 0x3feeb9b2769d2ca7, // k = 50
    0xbc87deccdc93a349, 0x3feeb6daa2cf6642, // k = 51
    0xbc78dec6bd0f385f, 0x3feeb42b569d4f82, // k = 52
    0xbc861246ec7b5cf6, 0x3feeb1a4ca5d920f, // k = 53
    0x3c93350518fdd78e, 0x3feeaf4736b527da, // k = 54
    0x3c7b98b72f8a9b05, 0x3feead12d497c7fd, // k = 55
    0x3c9063e1e21c5409, 0x3feeab07dd485429, // k = 56
    0x3c34c7855019c6ea, 0x3feea9268a5946b7, // k = 57
    0x3c9432e62b64c035, 0x3feea76f15ad2148, // k = 58
    0xbc8ce44a6199769f, 0x3feea5e1b976dc09, // k = 59
    0xbc8c33c53bef4da8, 0x3feea47eb03a5585, // k = 60
    0xbc845378892be9ae, 0x3feea34634ccc320, // k = 61
    0xbc93cedd78565858, 0x3feea23882552225, // k = 62
    0x3c5710aa807e1964, 0x3feea155d44ca973, // k = 63
    0xbc93b3efbf5e2228, 0x3feea09e667f3bcd, // k = 64
    0xbc6a12ad8734b982, 0x3feea012750bdabf, // k = 65
    0xbc6367efb86da9ee, 0x3fee9fb23c651a2f, // k = 66
    0xbc80dc3d54e08851, 0x3fee9f7df9519484, // k = 67
    0xbc781f647e5a3ecf, 0x3fee9f75e8ec5f74, // k = 68
    0xbc86ee4ac08b7db0, 0x3fee9f9a48a58174, // k = 69
    0xbc8619321e55e68a, 0x3fee9feb564267c9, // k = 70
    0x3c909ccb5e09d4d3, 0x3feea0694fde5d3f, // k = 71
    0xbc7b32dcb94da51d, 0x3feea11473eb0187, // k = 72
    0x3c94ecfd5467c06b, 0x3feea1ed0130c132, // k = 73
    0x3c65ebe1abd66c55, 0x3feea2f336cf4e62, // k = 74
    0xbc88a1c52fb3cf42, 0x3feea427543e1a12, // k = 75
    0xbc9369b6f13b3734, 0x3feea589994cce13, // k = 76
    0xbc805e843a19ff1e, 0x3feea71a4623c7ad, // k = 77
    0xbc94d450d872576e, 0x3feea8d99b4492ed, // k = 78
    0x3c90ad675b0e8a00, 0x3feeaac7d98a6699, // k = 79
    0x3c8db72fc1f0eab4, 0x3feeace5422aa0db, // k = 80
    0xbc65b6609cc5e7ff, 0x3feeaf3216b5448c, // k = 81
    0x3c7bf68359f35f44, 0x3feeb1ae99157736, // k = 82
    0xbc93091fa71e3d83, 0x3feeb45b0b91ffc6, // k = 83
    0xbc5da9b88b6c1e29, 0x3feeb737b0cdc5e5, // k = 84
    0xbc6c23f97c90b959, 0x3feeba44cbc8520f, // k = 85
    0xbc92434322f4f9aa, 0x3feebd829fde4e50, // k = 86
    0xbc85ca6cd7668e4b, 0x3feec0f170ca07ba, // k = 87
    0x3c71affc2b91ce27, 0x3feec49182a3f090, // k = 88
    0x3c6dd235e10a73bb, 0x3feec86319e32323, // k = 89
    0xbc87c50422622263, 0x3feecc667b5de565, // k = 90
    0x3c8b1c86e3e231d5, 0x3feed09bec4a2d33, // k = 91
    0xbc91bbd1d3bcbb15, 0x3feed503b23e255d, // k = 92
    0x3c90cc319cee31d2, 0x3feed99e1330b358, // k = 93
    0x3c8469846e735ab3, 0x3feede6b5579fdbf, // k = 94
    0xbc82dfcd978e9db4, 0x3feee36bbfd3f37a, // k = 95
    0x3c8c1a7792cb3387, 0x3feee89f995ad3ad, // k = 96
    0xbc907b8f4ad1d9fa, 0x3feeee07298db666, // k = 97
    0xbc55c3d956dcaeba, 0x3feef3a2b84f15fb, // k = 98
    0xbc90a40e3da6f640, 0x3feef9728de5593a, // k = 99
    0xbc68d6f438ad9334, 0x3feeff76f2fb5e47, // k = 100
    0xbc91eee26b588a35, 0x3fef05b030a1064a, // k = 101
    0x3c74ffd70a5fddcd, 0x3fef0c1e904bc1d2, // k = 102
    0xbc91bdfbfa9298ac, 0x3fef12c25bd71e09, // k = 103
    0x3c736eae30af0cb3, 0x3fef199bdd85529c, // k = 104
    0x3c8ee3325c9ffd94, 0x3fef20ab5fffd07a, // k = 105
    0x3c84e08fd10959ac, 0x3fef27f12e57d14b, // k = 106
    0x3c63cdaf384e1a67, 0x3fef2f6d9406e7b5, // k = 107
    0x3c676b2c6c921968, 0x3fef3720dcef9069, // k = 108
    0xbc808a1883ccb5d2, 0x3fef3f0b555dc3fa, // k = 109
    0xbc8fad5d3ffffa6f, 0x3fef472d4a07897c, // k = 110
    0xbc900dae3875a949, 0x3fef4f87080d89f2, // k = 111
    0x3c74a385a63d07a7, 0x3fef5818dcfba487, // k = 112
    0xbc82919e2040220f, 0x3fef60e316c98398, // k = 113
    0x3c8e5a50d5c192ac, 0x3fef69e603db3285, // k = 114
    0x3c843a59ac016b4b, 0x3fef7321f301b460, // k = 115
    0xbc82d52107b43e1f, 0x3fef7c97337b9b5f, // k = 116
    0xbc892ab93b470dc9, 0x3fef864614f5a129, // k = 117
    0x3c74b604603a88d3, 0x3fef902ee78b3ff6, // k = 118
    0x3c83c5ec519d7271, 0x3fef9a51fbc74c83, // k = 119
    0xbc8ff7128fd391f0, 0x3fefa4afa2a490da, // k = 120
    0xbc8dae98e223747d, 0x3fefaf482d8e67f1, // k = 121
    0x3c8ec3bc41aa2008, 0x3fefba1bee615a27, // k = 122
    0x3c842b94c3a9eb32, 0x3fefc52b376bba97, // k = 123
    0x3c8a64a931d185ee, 0x3fefd0765b6e4540, // k = 124
    0xbc8e37bae43be3ed, 0x3fefdbfdad9cbe14, // k = 125
    0x3c77893b4d91cd9d, 0x3fefe7c1819e90d8, // k = 126
    0x3c5305c14160cc89, 0x3feff3c22b8f71f1, // k = 127
];

/// e^x, the bits of glibc's exp (see the module's documentation).
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    let abstop = ((x.to_bits() >> 52) & 0x7ff) as u32;
    if abstop.wrapping_sub(0x3c9) > 0x3e {
        return x.exp();
    }
    let z = x.mul_add(INV_LN2_N, SHIFT);
    let ki = z.to_bits();
    let kd = z - SHIFT;
    let r = kd.mul_add(NEG_LN2_LO_N, kd.mul_add(NEG_LN2_HI_N, x));
    let j = 2 * (ki & 0x7f) as usize;
    let tail = f64::from_bits(TABLE[j]);
    let scale = f64::from_bits(TABLE[j + 1].wrapping_add(ki << 45));
    let r2 = r * r;
    let low = r.mul_add(C3, C2);
    let high = r.mul_add(C5, C4);
    let tmp = (r2 * r2).mul_add(high, low.mul_add(r2, r + tail));
    scale.mul_add(tmp, scale)
}

#[cfg(test)]
mod tests {
    use super::exp;

    /// Truth: glibc's exp, on a CPU with FMA (where glibc runs the variant whose operation
    /// order this follows): the same bits for 2·10^6 arguments spread over the whole range of
    /// the table method (every table entry, both signs, |x| from 2^-54 to 512), its edges, and
    /// the arguments the stall deltas take.
    #[test]
    fn exp_is_glibc_exp_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if !std::arch::is_x86_feature_detected!("fma") {
            eprintln!("no FMA on this CPU: glibc's exp is its other variant; nothing to compare");
            return;
        }
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut xs: Vec<f64> = Vec::new();
        for _ in 0..1_000_000 {
            // Uniform in the exponent: |x| = 2^e (1 + f), e in [-55, 9].
            let u = next();
            let e = (u % 65) as i32 - 55;
            let f = (next() >> 12) as f64 / (1u64 << 52) as f64;
            let x = (1.0 + f) * 2f64.powi(e);
            xs.push(if u & (1 << 40) == 0 { x } else { -x });
        }
        for _ in 0..1_000_000 {
            // Uniform in value over the stall deltas' range.
            xs.push((next() >> 11) as f64 / (1u64 << 53) as f64 * 60.0 - 40.0);
        }
        for x in [0.0, -0.0, 2f64.powi(-54), -(2f64.powi(-54)), 511.999, -511.999, 512.0, -512.0, 709.7, -745.1,
                  f64::MIN_POSITIVE, f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1.0, -1.0, std::f64::consts::LN_2] {
            xs.push(x);
            xs.push(f64::from_bits(x.to_bits().wrapping_add(1)));
            xs.push(f64::from_bits(x.to_bits().wrapping_sub(1)));
        }
        let bad: Vec<_> = xs.iter().filter(|x| exp(**x).to_bits() != x.exp().to_bits()).take(5).collect();
        assert!(bad.is_empty(), "differs from glibc's exp at {bad:?}");
    }
}
