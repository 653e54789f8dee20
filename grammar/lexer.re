/* lexer.re — re2c lexer of work-instruction plans.
 *
 * Tokens are spans of the source (text + length) with file, line and column;
 * columns count UTF-8 code points.  Keywords are case-insensitive; words are
 * letters (ASCII or any non-ASCII UTF-8 letter), digits, '_' and '-', starting
 * with a letter; "30cm" splits into a number and a unit when the suffix is a
 * known unit, else it is one word ("3a").  '#' starts a comment to the end of
 * the line.  Bad bytes are reported and skipped. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "grammar/internal.h"
#include "parser.h"

/* Canonical spellings of the keywords, for messages and dumps (the rules
 * below also accept "go", "side-step" and "onto"). */
static const char *const keyword_names[] = {
    [TK_WALK] = "walk",   [TK_TURN] = "turn",         [TK_SIDESTEP] = "sidestep", [TK_PICK] = "pick",
    [TK_PLACE] = "place", [TK_PUT] = "put",           [TK_CARRY] = "carry",       [TK_INSERT] = "insert",
    [TK_SCREW] = "screw", [TK_TRANSFER] = "transfer", [TK_LOOK] = "look",         [TK_WAIT] = "wait",
    [TK_SCENE] = "scene", [TK_TO] = "to",             [TK_VIA] = "via",           [TK_FACING] = "facing",
    [TK_BY] = "by",       [TK_FROM] = "from",         [TK_UP] = "up",             [TK_WITH] = "with",
    [TK_THE] = "the",     [TK_LEFT] = "left",         [TK_RIGHT] = "right",       [TK_BOTH] = "both",
    [TK_HAND] = "hand",   [TK_HANDS] = "hands",       [TK_ON] = "on",             [TK_IN] = "in",
    [TK_AT] = "at",       [TK_INTO] = "into",         [TK_USING] = "using",       [TK_TURNS] = "turns",
    [TK_FOR] = "for",     [TK_AND] = "and",           [TK_IT] = "it",             [TK_THEM] = "them",
};

const char *lexer_keyword(int kind)
{
    if (kind < 0 || (size_t)kind >= sizeof keyword_names / sizeof keyword_names[0]) return NULL;
    return keyword_names[kind];
}

const char *lexer_kind_name(int kind, char *buf, size_t size)
{
    switch (kind) {
    case 0: return "end of input";
    case TK_DOT: return "'.'";
    case TK_COMMA: return "','";
    case TK_WORD: return "a word";
    case TK_NUMBER: return "a number";
    case TK_STRING: return "a quoted name";
    case TK_DEGREE: return "'°'";
    default: break;
    }
    const char *kw = lexer_keyword(kind);
    snprintf(buf, size, "'%s'", kw ? kw : "?");
    return buf;
}

void lexer_init(lexer *lx, const char *file, const char *src, size_t len, diag_sink *d)
{
    memset(lx, 0, sizeof *lx);
    lx->file = file;
    lx->src = src;
    lx->len = len;
    lx->cur = src;
    lx->line_start = src;
    lx->line = 1;
    lx->col_pos = src;
    lx->col_at = 1;
    lx->d = d;
    lx->error_base = d->errors;
}

/* Column of p on the current line, counted on from the last query. */
static int column_of(lexer *lx, const char *p)
{
    for (; lx->col_pos < p; lx->col_pos++)
        if (((unsigned char)*lx->col_pos & 0xC0) != 0x80) lx->col_at++;
    return lx->col_at;
}

static ast_span span_of(lexer *lx, const char *start, const char *end)
{
    ast_span s = {lx->file, lx->line, column_of(lx, start), (size_t)(start - lx->src), (size_t)(end - start)};
    return s;
}

static void lex_error(lexer *lx, const char *start, const char *end, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static void lex_error(lexer *lx, const char *start, const char *end, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    grammar_vdiag(lx->d, lx->src, lx->len, DIAG_ERROR, span_of(lx, start, end), fmt, ap);
    va_end(ap);
}

/* Length of the valid UTF-8 sequence at p (before end), or 0. */
static size_t utf8_len(const unsigned char *p, const unsigned char *end)
{
    size_t n = p[0] < 0x80 ? 1 : p[0] >= 0xC2 && p[0] <= 0xDF ? 2 : p[0] >= 0xE0 && p[0] <= 0xEF ? 3
                               : p[0] >= 0xF0 && p[0] <= 0xF4 ? 4 : 0;
    if (!n || (size_t)(end - p) < n) return 0;
    for (size_t i = 1; i < n; i++)
        if ((p[i] & 0xC0) != 0x80) return 0;
    if ((p[0] == 0xE0 && p[1] < 0xA0) || (p[0] == 0xED && p[1] > 0x9F) || (p[0] == 0xF0 && p[1] < 0x90) ||
        (p[0] == 0xF4 && p[1] > 0x8F))
        return 0; /* overlong, surrogate or beyond U+10FFFF */
    return n;
}

/* Reports bad UTF-8 and unknown escapes inside a string token. */
static void check_string(lexer *lx, const char *start, const char *end)
{
    const unsigned char *p = (const unsigned char *)start + 1, *e = (const unsigned char *)end;
    while (p < e) {
        if (*p == '\\' && p + 1 < e) {
            if (p[1] != '"' && p[1] != '\\') {
                size_t n = utf8_len(p + 1, e);
                lex_error(lx, (const char *)p, (const char *)p + 1 + (n ? n : 1),
                          "unknown escape '\\%.*s' in string (only \\\" and \\\\)", (int)(n ? n : 1),
                          (const char *)p + 1);
            }
            p += 2;
            continue;
        }
        size_t n = utf8_len(p, e);
        if (!n) {
            lex_error(lx, (const char *)p, (const char *)p + 1, "invalid UTF-8 byte 0x%02x in string", *p);
            n = 1;
        }
        p += n;
    }
}

static int emit(lexer *lx, grammar_token *t, int kind, const char *start, const char *end)
{
    t->kind = kind;
    t->text = start;
    t->at = span_of(lx, start, end);
    t->first_on_line = !lx->token_on_line;
    lx->token_on_line = 1;
    return kind;
}

int lexer_next(lexer *lx, grammar_token *t)
{
    if (lx->has_pending) {
        lx->has_pending = 0;
        *t = lx->pending;
        return t->kind;
    }
    const char *limit = lx->src + lx->len;
    for (;;) {
        if (lx->d->errors - lx->error_base >= GRAMMAR_MAX_ERRORS) {
            lx->stopped = 1;
            return emit(lx, t, 0, limit, limit);
        }
        const char *start = lx->cur;
        const char *YYMARKER = start;
        /*!re2c
            re2c:api:style = free-form;
            re2c:define:YYCTYPE = "unsigned char";
            re2c:define:YYCURSOR = "lx->cur";
            re2c:define:YYLIMIT = "limit";
            re2c:define:YYPEEK = "(unsigned char)*lx->cur";
            re2c:define:YYSKIP = "++lx->cur;";
            re2c:define:YYBACKUP = "YYMARKER = lx->cur;";
            re2c:define:YYRESTORE = "lx->cur = YYMARKER;";
            re2c:define:YYLESSTHAN = "(limit - lx->cur) < @@";
            re2c:yyfill:enable = 0;
            re2c:eof = 0;

            u8c      = [\x80-\xbf];
            u8letter = "\xc2" [\x80-\x9f\xa1-\xaf\xb1-\xbf] | [\xc3-\xdf] u8c
                     | "\xe0" [\xa0-\xbf] u8c | [\xe1-\xec\xee\xef] u8c u8c | "\xed" [\x80-\x9f] u8c
                     | "\xf0" [\x90-\xbf] u8c u8c | [\xf1-\xf3] u8c u8c u8c | "\xf4" [\x80-\x8f] u8c u8c;
            letter   = [a-zA-Z_] | u8letter;
            wordch   = letter | [0-9] | "-";
            number   = "-"? [0-9]+ ("." [0-9]+)?;
            strch    = [^"\\\n\r\x00] | "\\" [^\n\r\x00];

            $                       { return emit(lx, t, 0, start, start); }
            [ \t\r\f\v]+ | "\xc2\xa0" { continue; }
            "\n"                    { lx->line++; lx->line_start = lx->col_pos = lx->cur; lx->col_at = 1;
                                      lx->token_on_line = 0; continue; }
            "#" [^\n\x00]*          { continue; }
            "."                     { return emit(lx, t, TK_DOT, start, lx->cur); }
            ","                     { return emit(lx, t, TK_COMMA, start, lx->cur); }
            "\xc2\xb0"              { return emit(lx, t, TK_DEGREE, start, lx->cur); }
            number                  { return emit(lx, t, TK_NUMBER, start, lx->cur); }
            number letter wordch*   {
                const char *unit = start + (*start == '-');
                while (*unit == '.' || (*unit >= '0' && *unit <= '9')) unit++;
                ast_qty_kind kind;
                double scale;
                if (grammar_unit_lookup(unit, (size_t)(lx->cur - unit), &kind, &scale) < 0)
                    return emit(lx, t, TK_WORD, start, lx->cur);
                emit(lx, t, TK_NUMBER, start, unit); /* positions are counted in order */
                emit(lx, &lx->pending, TK_WORD, unit, lx->cur);
                lx->has_pending = 1;
                return TK_NUMBER;
            }
            /* keywords, case-insensitive; a longer word ("walker") is a WORD */
            'walk' | 'go'           { return emit(lx, t, TK_WALK, start, lx->cur); }
            'turn'                  { return emit(lx, t, TK_TURN, start, lx->cur); }
            'sidestep' | 'side-step' { return emit(lx, t, TK_SIDESTEP, start, lx->cur); }
            'pick'                  { return emit(lx, t, TK_PICK, start, lx->cur); }
            'place'                 { return emit(lx, t, TK_PLACE, start, lx->cur); }
            'put'                   { return emit(lx, t, TK_PUT, start, lx->cur); }
            'carry'                 { return emit(lx, t, TK_CARRY, start, lx->cur); }
            'insert'                { return emit(lx, t, TK_INSERT, start, lx->cur); }
            'screw'                 { return emit(lx, t, TK_SCREW, start, lx->cur); }
            'transfer'              { return emit(lx, t, TK_TRANSFER, start, lx->cur); }
            'look'                  { return emit(lx, t, TK_LOOK, start, lx->cur); }
            'wait'                  { return emit(lx, t, TK_WAIT, start, lx->cur); }
            'scene'                 { return emit(lx, t, TK_SCENE, start, lx->cur); }
            'to'                    { return emit(lx, t, TK_TO, start, lx->cur); }
            'via'                   { return emit(lx, t, TK_VIA, start, lx->cur); }
            'facing'                { return emit(lx, t, TK_FACING, start, lx->cur); }
            'by'                    { return emit(lx, t, TK_BY, start, lx->cur); }
            'from'                  { return emit(lx, t, TK_FROM, start, lx->cur); }
            'up'                    { return emit(lx, t, TK_UP, start, lx->cur); }
            'with'                  { return emit(lx, t, TK_WITH, start, lx->cur); }
            'the'                   { return emit(lx, t, TK_THE, start, lx->cur); }
            'left'                  { return emit(lx, t, TK_LEFT, start, lx->cur); }
            'right'                 { return emit(lx, t, TK_RIGHT, start, lx->cur); }
            'both'                  { return emit(lx, t, TK_BOTH, start, lx->cur); }
            'hand'                  { return emit(lx, t, TK_HAND, start, lx->cur); }
            'hands'                 { return emit(lx, t, TK_HANDS, start, lx->cur); }
            'on' | 'onto'           { return emit(lx, t, TK_ON, start, lx->cur); }
            'in'                    { return emit(lx, t, TK_IN, start, lx->cur); }
            'at'                    { return emit(lx, t, TK_AT, start, lx->cur); }
            'into'                  { return emit(lx, t, TK_INTO, start, lx->cur); }
            'using'                 { return emit(lx, t, TK_USING, start, lx->cur); }
            'turns'                 { return emit(lx, t, TK_TURNS, start, lx->cur); }
            'for'                   { return emit(lx, t, TK_FOR, start, lx->cur); }
            'and'                   { return emit(lx, t, TK_AND, start, lx->cur); }
            'it'                    { return emit(lx, t, TK_IT, start, lx->cur); }
            'them'                  { return emit(lx, t, TK_THEM, start, lx->cur); }
            letter wordch*          { return emit(lx, t, TK_WORD, start, lx->cur); }
            ["] strch* ["]          { check_string(lx, start, lx->cur - 1); return emit(lx, t, TK_STRING, start, lx->cur); }
            ["] strch*              {
                lex_error(lx, start, lx->cur, "unterminated string (missing closing '\"')");
                check_string(lx, start, lx->cur);
                return emit(lx, t, TK_STRING, start, lx->cur);
            }
            *                       {
                unsigned char b = (unsigned char)*start;
                if (b >= 0x80) lex_error(lx, start, lx->cur, "invalid UTF-8 byte 0x%02x", b);
                else if (b >= 0x20 && b < 0x7F) lex_error(lx, start, lx->cur, "unexpected character '%c'", b);
                else lex_error(lx, start, lx->cur, "unexpected control character 0x%02x", b);
                continue;
            }
        */
    }
}
