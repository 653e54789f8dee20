/* dump.c — --emit=ast: the tree as S-expressions, one instruction per line,
 * positions as line:col.  Deterministic: same plan, same bytes. */
#include <stdio.h>

#include "grammar/grammar.h"

static void put_string(FILE *out, const char *s)
{
    fputc('"', out);
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') fprintf(out, "\\%c", ch);
        else if (ch < 0x20 || ch == 0x7F) fprintf(out, "\\x%02x", ch);
        else fputc(ch, out);
    }
    fputc('"', out);
}

static void put_pos(FILE *out, ast_span s) { fprintf(out, "%d:%d", s.line, s.col); }

static void put_np(FILE *out, const ast_np *np)
{
    fputs("(np ", out);
    put_pos(out, np->span);
    switch (np->kind) {
    case AST_NP_IT: fputs(" it)", out); return;
    case AST_NP_THEM: fputs(" them)", out); return;
    case AST_NP_NAME:
        fputs(" (name ", out);
        put_string(out, np->text);
        fputs("))", out);
        return;
    case AST_NP_WORDS: break;
    }
    fputc(' ', out);
    put_string(out, np->text);
    if (np->has_article) fputs(" the", out);
    for (size_t i = 0; i < np->noun; i++) {
        fputs(" (adj ", out);
        put_string(out, np->words[i].text);
        fputc(')', out);
    }
    fputs(" (noun ", out);
    put_string(out, np->words[np->noun].text);
    fputc(')', out);
    if (np->ident >= 0) {
        fputs(" (id ", out);
        put_string(out, np->words[np->ident].text);
        fputc(')', out);
    }
    fputc(')', out);
}

static void put_field_np(FILE *out, const char *name, const ast_np *np)
{
    if (!np) return;
    fprintf(out, " (%s ", name);
    put_np(out, np);
    fputc(')', out);
}

static void put_quantity(FILE *out, const ast_quantity *q)
{
    fprintf(out, "(%s ", ast_qty_kind_name(q->kind));
    put_pos(out, q->span);
    fprintf(out, " %.10g ", q->value);
    put_string(out, q->text);
    fputc(')', out);
}

static const char *target_name(const ast_instr *in)
{
    switch (in->kind) {
    case AST_PLACE: return ast_prep_name(in->prep);
    case AST_INSERT:
    case AST_SCREW: return "into";
    default: return "to";
    }
}

static void put_instr(FILE *out, const ast_instr *in)
{
    fprintf(out, "  (%s ", ast_kind_name(in->kind));
    put_pos(out, in->span);
    fputs(" (verb ", out);
    put_string(out, in->verb);
    fputc(')', out);
    if (in->side != AST_SIDE_NONE) fprintf(out, " (side %s)", ast_side_name(in->side));
    put_field_np(out, in->kind == AST_LOOK ? "at" : in->kind == AST_TURN_TO ? "to" : "object", in->object);
    put_field_np(out, target_name(in), in->target);
    put_field_np(out, "from", in->from);
    if (in->via.count) {
        fputs(" (via", out);
        for (size_t i = 0; i < in->via.count; i++) {
            fputc(' ', out);
            put_np(out, in->via.items[i]);
        }
        fputc(')', out);
    }
    put_field_np(out, "facing", in->facing_object);
    if (in->facing_angle) {
        fputs(" (facing ", out);
        put_quantity(out, in->facing_angle);
        fputc(')', out);
    }
    if (in->amount) {
        fputc(' ', out);
        put_quantity(out, in->amount);
    }
    if (in->hand != AST_HAND_ANY) fprintf(out, " (hand %s)", ast_hand_name(in->hand));
    put_field_np(out, "using", in->tool);
    if (in->turns > 0) fprintf(out, " (turns %.10g)", in->turns);
    fputs(")\n", out);
}

void ast_dump(const ast_plan *plan, FILE *out)
{
    fputs("(plan ", out);
    put_string(out, plan->file);
    fputc('\n', out);
    if (plan->scene) {
        fputs("  (scene ", out);
        put_pos(out, plan->scene_span);
        fputc(' ', out);
        put_string(out, plan->scene);
        fputs(")\n", out);
    }
    for (size_t i = 0; i < plan->count; i++) put_instr(out, plan->items[i]);
    fputs(")\n", out);
}
