/* parser.y — lemon grammar of work-instruction plans.
 *
 * One instruction per sentence, ended by '.'.  Actions only call the
 * constructors of internal.h.  A noun phrase is "[the] word (word|number)*",
 * "it", "them" or a quoted name; sema decides what the words mean.  Keywords
 * that also make sense as words of a name (the left bin, the screw, the hand
 * drill) fall back to WORD wherever a keyword is not expected.  Errors
 * resynchronise at the next '.' (sentence ::= error DOT); the driver in
 * grammar.c adds the missing-'.' diagnosis. */

%name mc_parse
%token_prefix TK_
%token_type {grammar_token}
%extra_argument {grammar_ctx *ctx}

%include {
#include <stdlib.h>
#include "grammar/internal.h"
}

/* Tokens are spans into the source: nothing to free. */
%token_destructor { (void)ctx; (void)$$; }

%syntax_error { grammar_syntax_error(ctx, yymajor, &TOKEN); }
%stack_overflow { ctx->overflow = 1; }

/* Token order fixes the TK_ codes (and the order of "expected ..." lists). */
%token DOT COMMA WORD NUMBER STRING DEGREE
       WALK TURN SIDESTEP PICK PLACE PUT CARRY INSERT SCREW TRANSFER LOOK WAIT SCENE
       TO VIA FACING BY FROM UP WITH THE LEFT RIGHT BOTH HAND HANDS ON IN AT INTO USING
       TURNS FOR AND IT THEM.

%fallback WORD PLACE INSERT SCREW LEFT RIGHT HAND HANDS.

plan ::= sentences.

sentences ::= .
sentences ::= sentences sentence.

sentence ::= instr(I) DOT(E).                 { astb_sentence(ctx, I, &E); }
sentence ::= SCENE(K) STRING(N) DOT(E).       { astb_scene(ctx, &K, &N, &E); }
/* Resynchronise at the next '.'; report errors of the next sentence even when
 * it follows within three tokens (lemon's default would swallow them). */
sentence ::= error DOT.                       { yypParser->yyerrcnt = -1; }

%type instr {ast_instr *}
%destructor instr { astb_instr_free($$); }

instr(A) ::= WALK(V) TO np(P) walk_mods(M).            { A = astb_walk(ctx, &V, P, M); }
instr(A) ::= TURN(V) side(S).                          { A = astb_turn(ctx, &V, &S, NULL, 0); }
instr(A) ::= TURN(V) side(S) quantity(Q).              { A = astb_turn(ctx, &V, &S, Q, 1); }
instr(A) ::= TURN(V) side(S) BY quantity(Q).           { A = astb_turn(ctx, &V, &S, Q, 1); }
instr(A) ::= TURN(V) TO np(O).                         { A = astb_turn_to(ctx, &V, O); }
instr(A) ::= SIDESTEP(V) side(S) quantity(Q).          { A = astb_sidestep(ctx, &V, &S, Q); }
instr(A) ::= PICK(V) np(O) pick_mods(M).               { A = astb_pick(ctx, &V, NULL, O, M); }
instr(A) ::= PICK(V) UP(U) np(O) pick_mods(M).         { A = astb_pick(ctx, &V, &U, O, M); }
instr(A) ::= PICK(V) np(O) UP(U) pick_mods(M).         { A = astb_pick(ctx, &V, &U, O, M); }
instr(A) ::= put_verb(V) np(O) prep(R) np(P) hand_mods(M). { A = astb_place(ctx, &V, O, &R, P, M); }
instr(A) ::= CARRY(V) np(O) TO np(P) carry_mods(M).    { A = astb_carry(ctx, &V, O, P, M); }
instr(A) ::= INSERT(V) np(O) INTO np(P) hand_mods(M).  { A = astb_insert(ctx, AST_INSERT, &V, O, P, M); }
instr(A) ::= SCREW(V) np(O) INTO np(P) screw_mods(M).  { A = astb_insert(ctx, AST_SCREW, &V, O, P, M); }
instr(A) ::= TRANSFER(V) np(O) TO side(S) HAND.        { A = astb_transfer(ctx, &V, O, &S); }
instr(A) ::= TRANSFER(V) np(O) TO THE side(S) HAND.    { A = astb_transfer(ctx, &V, O, &S); }
instr(A) ::= LOOK(V) AT np(O).                         { A = astb_look(ctx, &V, O); }
instr(A) ::= WAIT(V) quantity(Q).                      { A = astb_wait(ctx, &V, Q); }
instr(A) ::= WAIT(V) FOR quantity(Q).                  { A = astb_wait(ctx, &V, Q); }

%type side {grammar_token}
side(A) ::= LEFT(T).  { A = T; }
side(A) ::= RIGHT(T). { A = T; }

%type put_verb {grammar_token}
put_verb(A) ::= PLACE(T). { A = T; }
put_verb(A) ::= PUT(T).   { A = T; }

%type prep {grammar_token}
prep(A) ::= ON(T). { A = T; }
prep(A) ::= IN(T). { A = T; }
prep(A) ::= AT(T). { A = T; }

/* ---------------------------------------------------------------- modifiers */

%type walk_mods {ast_instr *}
%destructor walk_mods { astb_instr_free($$); }
walk_mods(A) ::= .                               { A = astb_mods_empty(ctx); }
walk_mods(A) ::= walk_mods(B) via_mod(M).        { A = astb_mods_add(ctx, B, M); }
walk_mods(A) ::= walk_mods(B) facing_mod(M).     { A = astb_mods_add(ctx, B, M); }

%type pick_mods {ast_instr *}
%destructor pick_mods { astb_instr_free($$); }
pick_mods(A) ::= .                               { A = astb_mods_empty(ctx); }
pick_mods(A) ::= pick_mods(B) from_mod(M).       { A = astb_mods_add(ctx, B, M); }
pick_mods(A) ::= pick_mods(B) hand_mod(M).       { A = astb_mods_add(ctx, B, M); }

%type hand_mods {ast_instr *}
%destructor hand_mods { astb_instr_free($$); }
hand_mods(A) ::= .                               { A = astb_mods_empty(ctx); }
hand_mods(A) ::= hand_mods(B) hand_mod(M).       { A = astb_mods_add(ctx, B, M); }

%type carry_mods {ast_instr *}
%destructor carry_mods { astb_instr_free($$); }
carry_mods(A) ::= .                              { A = astb_mods_empty(ctx); }
carry_mods(A) ::= carry_mods(B) via_mod(M).      { A = astb_mods_add(ctx, B, M); }
carry_mods(A) ::= carry_mods(B) hand_mod(M).     { A = astb_mods_add(ctx, B, M); }

%type screw_mods {ast_instr *}
%destructor screw_mods { astb_instr_free($$); }
screw_mods(A) ::= .                              { A = astb_mods_empty(ctx); }
screw_mods(A) ::= screw_mods(B) hand_mod(M).     { A = astb_mods_add(ctx, B, M); }
screw_mods(A) ::= screw_mods(B) using_mod(M).    { A = astb_mods_add(ctx, B, M); }
screw_mods(A) ::= screw_mods(B) turns_mod(M).    { A = astb_mods_add(ctx, B, M); }

%type via_mod {ast_mod *}
%destructor via_mod { astb_mod_free($$); }
via_mod(A) ::= VIA(K) np_list(L).                { A = astb_mod_via(ctx, &K, L); }

%type facing_mod {ast_mod *}
%destructor facing_mod { astb_mod_free($$); }
facing_mod(A) ::= FACING(K) np(N).               { A = astb_mod_np(ctx, MOD_FACING, &K, N); }
facing_mod(A) ::= FACING(K) quantity(Q).         { A = astb_mod_facing_angle(ctx, &K, Q); }

%type from_mod {ast_mod *}
%destructor from_mod { astb_mod_free($$); }
from_mod(A) ::= FROM(K) np(N).                   { A = astb_mod_np(ctx, MOD_FROM, &K, N); }

%type using_mod {ast_mod *}
%destructor using_mod { astb_mod_free($$); }
using_mod(A) ::= USING(K) np(N).                 { A = astb_mod_np(ctx, MOD_USING, &K, N); }

%type hand_mod {ast_mod *}
%destructor hand_mod { astb_mod_free($$); }
hand_mod(A) ::= WITH(K) side(S) HAND(E).         { A = astb_mod_hand(ctx, &K, &S, &E); }
hand_mod(A) ::= WITH(K) THE side(S) HAND(E).     { A = astb_mod_hand(ctx, &K, &S, &E); }
hand_mod(A) ::= WITH(K) BOTH(S) HANDS(E).        { A = astb_mod_hand(ctx, &K, &S, &E); }

%type turns_mod {ast_mod *}
%destructor turns_mod { astb_mod_free($$); }
turns_mod(A) ::= WITH(K) NUMBER(N) TURNS(E).     { A = astb_mod_turns(ctx, &K, &N, &E); }
turns_mod(A) ::= WITH(K) NUMBER(N) TURN(E).      { A = astb_mod_turns(ctx, &K, &N, &E); }

/* ---------------------------------------------------------------- noun phrases */

%type np_list {ast_np_list *}
%destructor np_list { astb_list_free($$); }
np_list(A) ::= np(N).                            { A = astb_list_start(ctx, N); }
np_list(A) ::= np_list(B) COMMA np(N).           { A = astb_list_add(ctx, B, N); }
np_list(A) ::= np_list(B) AND np(N).             { A = astb_list_add(ctx, B, N); }

%type np {ast_np *}
%destructor np { astb_np_free($$); }
np(A) ::= THE(T) words(W).                       { A = astb_np_finish(ctx, &T, W); }
np(A) ::= words(W).                              { A = astb_np_finish(ctx, NULL, W); }
np(A) ::= IT(T).                                 { A = astb_np_pronoun(ctx, &T); }
np(A) ::= THEM(T).                               { A = astb_np_pronoun(ctx, &T); }
np(A) ::= STRING(T).                             { A = astb_np_name(ctx, &T); }

%type words {ast_np *}
%destructor words { astb_np_free($$); }
words(A) ::= WORD(T).                            { A = astb_words_start(ctx, &T); }
words(A) ::= words(B) WORD(T).                   { A = astb_words_add(ctx, B, &T); }
words(A) ::= words(B) NUMBER(T).                 { A = astb_words_add(ctx, B, &T); }

%type quantity {ast_quantity *}
%destructor quantity { astb_quantity_free($$); }
quantity(A) ::= NUMBER(N).                       { A = astb_quantity(ctx, &N, NULL); }
quantity(A) ::= NUMBER(N) WORD(U).               { A = astb_quantity(ctx, &N, &U); }
quantity(A) ::= NUMBER(N) DEGREE(U).             { A = astb_quantity(ctx, &N, &U); }

%code {
/* Look-ahead query used for diagnostics: replays the reductions the parser
 * would make on `kind` over a copy of its state stack, and tells whether the
 * token would then be shifted.  Exact for LALR tables even with default
 * reductions, unlike a single table lookup. */
int mc_parse_accepts(void *parser, int kind)
{
    yyParser *p = parser;
    YYACTIONTYPE stack[YYSTACKDEPTH + 1];
    int top = (int)(p->yytos - p->yystack);
    for (int i = 0; i <= top; i++) stack[i] = p->yystack[i].stateno;
    for (;;) {
        YYACTIONTYPE act = yy_find_shift_action((YYCODETYPE)kind, stack[top]);
        if (act >= YY_MIN_REDUCE) {
            unsigned rule = act - YY_MIN_REDUCE;
            top += yyRuleInfoNRhs[rule];
            if (top < 0 || top >= YYSTACKDEPTH) return 0;
            stack[top + 1] = yy_find_reduce_action(stack[top], (YYCODETYPE)yyRuleInfoLhs[rule]);
            top++;
        } else {
            return act <= YY_MAX_SHIFTREDUCE || act == YY_ACCEPT_ACTION;
        }
    }
}

int mc_parse_in_recovery(void *parser)
{
    yyParser *p = parser;
    return p->yytos->major == YYERRORSYMBOL;
}
}
